"""``wheelrail receptance``: the stationary point receptance alpha(f; s) of a scenario's track.

A harmonic force F e^{i omega t} at rest on the rail at s [m] past a sleeper, the response
alpha F e^{i omega t} there (m/N):

* the discrete track: :meth:`track_model.discrete.modal.RingModes.receptance` of the scenario's
  ring (the same modes as its runs), any s;
* the dynamic continuous track: alpha(Omega; 0) of Eq. 4-6 at v = 0 (the load at rest;
  :func:`track_model.green.alpha_array`), the same at every s (the foundation is uniform);
* the quasi-static track: its response w = alpha(0; v) P at every frequency (Eq. 5).

``receptance.csv`` has one row per (f, s): f [Hz], s [m], re, im, abs [m/N], phase [rad];
``receptance.png`` is |alpha| against f, log-log, one line per s.
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from ..atomic import atomic_write_bytes
from ..errors import ScenarioError
from ..model.choices import TrackModel
from ..model.scenario import Scenario

#: Defaults of the command: 10 Hz to 3 kHz, 2000 log-spaced points (the band track engineers compare).
F_MIN, F_MAX, POINTS = 10.0, 3000.0, 2000


def frequencies(f_min: float = F_MIN, f_max: float = F_MAX, points: int = POINTS) -> np.ndarray:
    """``points`` log-spaced frequencies [Hz] from f_min to f_max; one-line ScenarioError otherwise."""
    if not (isinstance(f_min, (int, float)) and math.isfinite(f_min) and f_min > 0):
        raise ScenarioError(f"--f-min must be a finite frequency > 0 Hz, got {f_min!r}")
    if not (isinstance(f_max, (int, float)) and math.isfinite(f_max) and f_max > f_min):
        raise ScenarioError(f"--f-max must be a finite frequency > --f-min = {f_min:g} Hz, got {f_max!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ScenarioError(f"--points must be an integer >= 2, got {points!r}")
    return np.geomspace(f_min, f_max, points)


def point_receptance(scenario: Scenario, f: np.ndarray, s: Sequence[float]) -> np.ndarray:
    """alpha(f; s) [m/N], complex, (len(f), len(s)) of the scenario's track (module docstring)."""
    s = [float(x) for x in s]
    if not s or not all(math.isfinite(x) for x in s):
        raise ScenarioError(f"--s must be finite positions in m past a sleeper, got {s!r}")
    model = scenario.track.track_model
    if model == TrackModel.DISCRETE:
        from ..model.fit_cache import cached_ring_modes

        return cached_ring_modes(scenario.track.discrete).receptance(f, s)
    if model == TrackModel.DYNAMIC:
        from track_model.green import alpha_array

        alpha = alpha_array(scenario.track.params, 0.0, 2.0 * math.pi * np.asarray(f))
    else:
        alpha = np.full(len(f), complex(scenario.alpha0))
    return np.repeat(alpha[:, None], len(s), axis=1)


def receptance_csv(f: np.ndarray, s: Sequence[float], alpha: np.ndarray) -> bytes:
    """One row per (f, s): f, s, re, im, abs, phase."""
    ff, ss = np.meshgrid(f, np.asarray(s, dtype=float), indexing="ij")
    a = alpha.ravel()
    data = np.column_stack([ff.ravel(), ss.ravel(), a.real, a.imag, np.abs(a), np.angle(a)])
    buf = io.StringIO()
    buf.write("f,s,re,im,abs,phase\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.17g")
    return buf.getvalue().encode()


def receptance_png(scenario: Scenario, f: np.ndarray, s: Sequence[float], alpha: np.ndarray) -> bytes:
    """|alpha(f; s)| against f, log-log, one line per s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for j, x in enumerate(s):
        ax.loglog(f, np.abs(alpha[:, j]), lw=1.0, label=f"s = {x:g} m")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel(r"$|\alpha(f; s)|$ [m/N]")
    ax.set_title(f"{scenario.name}: point receptance, track_model = {scenario.track.track_model.value}", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def write_receptance(out: Path, scenario: Scenario, s: Sequence[float], f_min: float = F_MIN, f_max: float = F_MAX,
                     points: int = POINTS, plot: bool = True) -> list[Path]:
    """Write ``receptance.csv`` (and ``receptance.png``) into the folder ``out``; the paths written."""
    f = frequencies(f_min, f_max, points)
    alpha = point_receptance(scenario, f, s)
    paths = [out / "receptance.csv"]
    atomic_write_bytes(paths[0], receptance_csv(f, s, alpha))
    if plot:
        paths.append(out / "receptance.png")
        atomic_write_bytes(paths[1], receptance_png(scenario, f, s, alpha))
    return paths
