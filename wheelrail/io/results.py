"""Run outputs: timeseries.csv, summary.json and plot.png, each written atomically."""
from __future__ import annotations

import io
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_bytes
from ..cosim.master import SimulationResult
from ..model.choices import ContactLaw
from ..model.scenario import Scenario

#: Files a run writes into its folder.
RUN_FILES = ("timeseries.csv", "summary.json", "plot.png")


def safe_name(name: str) -> str:
    """A folder name from a scenario name: path separators, "..", leading dots and anything
    but letters, digits, "-", "_", "." become "_"; never empty."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "scenario"
    return cleaned.replace("..", "_")


def default_out_dir(scenario: Scenario) -> Path:
    """out/NAME for ``wheelrail run`` without --out (NAME sanitised: always inside out/)."""
    return Path("out") / safe_name(scenario.name)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None, so the JSON is standard."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def json_bytes(value: Any) -> bytes:
    """Standard JSON (no NaN or Infinity: they become null), indented, with a final newline."""
    return (json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n").encode()


def contact_loss_intervals(t: np.ndarray, P: np.ndarray) -> list[list[float]]:
    """[t_start, t_end] of each run of consecutive communication points t > t[0] with
    P <= 0 (the wheel off the rail); t_end is the last such point.  The start point is
    excluded: a run from rest starts with P = 0 by definition."""
    off = P <= 0.0
    off[0] = False
    out: list[list[float]] = []
    i, n = 0, len(t)
    while i < n:
        if off[i]:
            j = i
            while j + 1 < n and off[j + 1]:
                j += 1
            out.append([float(t[i]), float(t[j])])
            i = j + 1
        else:
            i += 1
    return out


def summary(scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
    """The run's key numbers (SI units; *_bar are normalised by w_static = P0 alpha(0))."""
    ws = scenario.w_static
    s: dict[str, Any] = {
        "P0": scenario.P0,
        "w_static": ws,
        "w0_bar_max": float(np.max(result.w0) / ws),
    }
    for i, wi in enumerate(result.w, start=1):
        s[f"w{i}_bar_max"] = float(np.max(wi) / ws)
    intervals = contact_loss_intervals(result.t, result.P) if scenario.contact == ContactLaw.HERTZ else []
    it = result.iterations[1:]
    s.update(
        P_max=float(np.max(result.P)),
        P_min=float(np.min(result.P)),
        contact_loss=intervals,
        contact_loss_s=float(sum(b - a for a, b in intervals) + scenario.step * len(intervals)),
        iterations_mean=float(np.mean(it)) if it.size else 0.0,
        iterations_max=int(np.max(it)) if it.size else 0,
        steps=int(it.size),
        flagged_steps=int(result.flagged.sum()),
        wall_s=result.wall_s,
        status=result.status,
        message=result.message,
        scenario=scenario.to_dict(),
    )
    return s


def timeseries_csv(scenario: Scenario, result: SimulationResult) -> bytes:
    ws = scenario.w_static
    n = len(result.w)
    cols = [("t", result.t), ("w0", result.w0)]
    cols += [(f"w{i}", result.w[i - 1]) for i in range(1, n + 1)]
    cols += [("P", result.P), ("z", result.z), ("w0_bar", result.w0 / ws)]
    cols += [(f"w{i}_bar", result.w[i - 1] / ws) for i in range(1, n + 1)]
    cols += [("iterations", result.iterations), ("flagged", result.flagged.astype(int))]
    buf = io.StringIO()
    buf.write(",".join(name for name, _ in cols) + "\n")
    data = np.column_stack([c for _, c in cols])
    np.savetxt(buf, data, delimiter=",", fmt="%.17g")
    return buf.getvalue().encode()


def plot_png(scenario: Scenario, result: SimulationResult) -> bytes:
    """Panels like the paper's Fig. 7–8: normalised deflections against t, and P/P0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ws = scenario.w_static
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=[3, 1.3])
    ax1.plot(result.t, result.w0 / ws, label=r"$\bar w_0$ (rail)", lw=1.2)
    for i, wi in enumerate(result.w, start=1):
        ax1.plot(result.t, wi / ws, label=rf"$\bar w_{i}$", lw=0.9)
    ax1.set_ylabel("normalised deflection")
    ax1.set_title(f"{scenario.name}: {scenario.description}", fontsize=9)
    ax1.legend(loc="upper right", fontsize=8, ncol=2)
    ax1.grid(alpha=0.3)
    ax2.plot(result.t, result.P / scenario.P0, color="k", lw=0.8)
    ax2.set_ylabel(r"$P/P_0$")
    ax2.set_xlabel("t [s]")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def write_run(out_dir: str | Path, scenario: Scenario, result: SimulationResult, plot: bool = True) -> dict[str, Any]:
    """Write timeseries.csv, summary.json (and plot.png) into out_dir; return the summary."""
    d = Path(out_dir)
    summ = summary(scenario, result)
    atomic_write_bytes(d / "timeseries.csv", timeseries_csv(scenario, result))
    if plot:
        atomic_write_bytes(d / "plot.png", plot_png(scenario, result))
    atomic_write_bytes(d / "summary.json", json_bytes(summ))
    return summ
