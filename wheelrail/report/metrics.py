"""The report's measured quantities, each a pure function of run series.

Definitions (w0_bar = w0 / w_static, w_static = P0 I(v)/2pi; windows are closed intervals
of communication points):

* corrugation window W = [x_z1/v, x_z2/v] (0.2-0.4 s for the paper's cases);
* contact lost: P <= 0 at a communication point t > 0; its duration is the number of such
  points times the step (the convention of ``wheelrail.output.summary``);
* Hertz vs permanent: peak ratio max_t w0(Hertz) / max_t w0(permanent) - 1 over the run;
  also the peak-to-peak amplitude on [SETTLE_T, tend] and the largest pointwise difference;
* rise caused by the corrugation: max_W w0(corrugated) / max_W w0(smooth) - 1, the smooth
  run being the same setup without the corrugation (Fig. 7b/8b); also against the static
  deflection (max_W w0_bar - 1) and the largest pointwise increase over the smooth run;
* approach to w0_bar = 1: mean and largest |w0_bar - 1| on [LATE_T, tend].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cases import Series

#: Start of the window for peak-to-peak amplitudes [s]: after the first swing of the
#: wheel-track mode (24 Hz, ~0.04 s period) released by the sudden load at t = 0.
SETTLE_T = 0.1
#: Start of the late window where the damped deflection is compared with 1 [s]: the last
#: 0.1 s of the paper's 0.6 s, ~2.4 periods of the wheel-track mode.
LATE_T = 0.5
#: Start of the window for the contact margin before the corrugation [s] (excludes the
#: start from rest, where P = 0 by definition).
MARGIN_T = 0.05
_EPS_T = 1e-9  # [s] tolerance on window ends (t = t0 + k h carries round-off)


def window(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Boolean mask of t0 <= t <= t1."""
    return (t >= t0 - _EPS_T) & (t <= t1 + _EPS_T)


def corrugation_window(series: Series) -> tuple[float, float]:
    s = series.scenario
    return s.irregularity.x_z1 / s.track.v, s.irregularity.x_z2 / s.track.v


@dataclass(frozen=True)
class ContactLoss:
    lost: bool
    duration_s: float
    first_t: float | None  # first t with P <= 0 [s], None if never


def contact_loss(series: Series, t0: float, t1: float) -> ContactLoss:
    """Loss of contact (P <= 0, t > 0) on [t0, t1]."""
    m = window(series.t, t0, t1) & (series.t > 0.0)
    off = m & (series.P <= 0.0)
    n = int(off.sum())
    first = float(series.t[off][0]) if n else None
    return ContactLoss(n > 0, n * series.scenario.run.step, first)


def hertz_vs_permanent(permanent: Series, hertz: Series) -> dict[str, float]:
    """Hertz against permanent contact, in percent (see the module docstring).  The two
    runs may use different steps (the dynamic track's permanent contact needs a finer one):
    peaks are taken on each run's own grid, the pointwise difference on the Hertz grid."""
    ws = permanent.w_static

    def p2p(s: Series) -> float:
        late = window(s.t, SETTLE_T, float(s.t[-1]))
        return float(np.max(s.w0[late]) - np.min(s.w0[late]))

    w0_perm = np.interp(hertz.t, permanent.t, permanent.w0)
    return {
        "peak_pct": 100.0 * (float(np.max(hertz.w0)) / float(np.max(permanent.w0)) - 1.0),
        "p2p_pct": 100.0 * (p2p(hertz) / p2p(permanent) - 1.0),
        "pointwise_pct": 100.0 * float(np.max(np.abs(hertz.w0 - w0_perm))) / ws,
        "w0_bar_max_permanent": float(np.max(permanent.w0)) / ws,
        "w0_bar_max_hertz": float(np.max(hertz.w0)) / ws,
    }


def corrugation_effect(smooth: Series, corrugated: Series) -> dict[str, float | bool | None]:
    """What the corrugation does on its window W (see the module docstring).  ``smooth``
    may run at another step (a short wavelength needs a finer one): it is interpolated
    linearly onto the corrugated run's grid."""
    t0, t1 = corrugation_window(corrugated)
    W = window(corrugated.t, t0, t1)
    ws, P0 = corrugated.w_static, corrugated.P0
    w0_smooth = np.interp(corrugated.t, smooth.t, smooth.w0)
    peak_c, peak_s = float(np.max(corrugated.w0[W])), float(np.max(w0_smooth[W]))
    loss = contact_loss(corrugated, t0, t1)
    run_loss = contact_loss(corrugated, 0.0, float(corrugated.t[-1]))
    pre = window(corrugated.t, MARGIN_T, t0) & (corrugated.t < t0 - _EPS_T)
    return {
        "contact_loss": loss.lost,
        "contact_loss_s": loss.duration_s,
        "first_loss_t": loss.first_t,
        "contact_loss_run_s": run_loss.duration_s,
        "rise_pct": 100.0 * (peak_c / peak_s - 1.0),
        "rise_over_static_pct": 100.0 * (peak_c / ws - 1.0),
        "increment_pct": 100.0 * float(np.max(corrugated.w0[W] - w0_smooth[W])) / ws,
        "w0_bar_max": peak_c / ws,
        "w0_bar_max_smooth": peak_s / ws,
        "P_max_over_P0": float(np.max(corrugated.P[W])) / P0,
        "P_min_over_P0": float(np.min(corrugated.P[W])) / P0,
        "P_min_before_over_P0": float(np.min(corrugated.P[pre])) / P0 if pre.any() else float("nan"),
    }


def approach_to_one(series: Series, t0: float = LATE_T) -> dict[str, float]:
    """Mean and largest deviation of w0_bar from 1 on [t0, tend]."""
    m = window(series.t, t0, float(series.t[-1]))
    wb = series.w0[m] / series.w_static
    return {"mean": float(np.mean(wb)), "max_dev": float(np.max(np.abs(wb - 1.0)))}


def fig5_agreement(series: Series, t_ref: np.ndarray, w0_ref: np.ndarray, w1_ref: np.ndarray) -> dict[str, float]:
    """Largest |w0_bar - w0_bar_ref| and |w1_bar - w1_bar_ref| over the run (reference
    interpolated linearly onto the run's grid; inputs w*_ref already normalised)."""
    ws = series.w_static
    r0 = np.interp(series.t, t_ref, w0_ref)
    r1 = np.interp(series.t, t_ref, w1_ref)
    return {
        "w0_max_abs_diff": float(np.max(np.abs(series.w0 / ws - r0))),
        "w1_max_abs_diff": float(np.max(np.abs(series.w[0] / ws - r1))),
        "w0_bar_max": float(np.max(series.w0)) / ws,
        "w0_bar_max_ref": float(np.max(w0_ref)),
    }
