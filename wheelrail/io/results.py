"""Run outputs: timeseries.csv, summary.json and plot.png, each written atomically."""
from __future__ import annotations

import io
import json
import math
import re
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from track_model.discrete.moving import bay_positions
from vehicle_model.contact_laws import LAWS

from ..atomic import atomic_write_bytes
from ..cosim.master import SimulationResult
from ..model.choices import TrackModel
from ..model.scenario import Scenario
from .gauges import GaugeSeries, gauges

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


def _gauge_summary(g: GaugeSeries | None, scenario: Scenario) -> dict[str, Any]:
    if g is None:
        return {}
    return {"gauges": [
        {"x_obs": x, "w_max": float(w.max()), "w_bar_max": float(w.max() / scenario.w_static),
         "M_max": float(M.max()), "M_min": float(M.min())}
        for x, w, M in zip(g.x_obs, g.w, g.M)
    ]}


def _wheels(scenario: Scenario, result: SimulationResult) -> list[dict[str, Any]]:
    """Each wheel's extremes and contact losses (a unilateral law only, e.g. Hertz: the others
    never lose contact); contact_loss_s sums the intervals' lengths plus a step each."""
    ws, P0 = scenario.w_static, scenario.P0
    hertz = LAWS[scenario.contact.law].unilateral
    wheels = []
    for i, (P, w0) in enumerate(zip(result.P, result.w0)):
        intervals = contact_loss_intervals(result.t, P) if hertz else []
        wheels.append({
            "wheel": i + 1, "trailing_m": scenario.trailing[i],
            "P_max_over_P0": float(P.max() / P0), "P_min_over_P0": float(P.min() / P0),
            "w0_bar_max": float(w0.max() / ws), "contact_loss": intervals,
            "contact_loss_s": float(sum(b - a for a, b in intervals) + scenario.run.step * len(intervals)),
        })
    return wheels


def _run_numbers(scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
    """The coupling's statistics over the steps, the run's status and its scenario."""
    it = result.iterations[1:]
    return {
        "iterations_mean": float(np.mean(it)) if it.size else 0.0,
        "iterations_max": int(np.max(it)) if it.size else 0,
        "steps": int(it.size), "flagged_steps": int(result.flagged.sum()), "wall_s": result.wall_s,
        "status": result.status, "message": result.message, "scenario": scenario.to_dict(),
    }


def summary(
    scenario: Scenario, result: SimulationResult, g: GaugeSeries | None = None, notes: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The run's key numbers (SI units; *_bar are normalised by w_static = P0 alpha(0));
    ``notes`` (a vehicle FMU's: where P0 came from, the coupling, ignored keys) under "vehicle_fmu".

    Over all wheels: w0_bar_max, P_max, P_min, contact_loss_s (the longest); one wheel adds
    w1_bar_max..wN_bar_max (the vehicle's DOFs) and its contact-loss intervals, several wheels
    n_contacts, the intervals per wheel and each wheel's own numbers under "wheels"."""
    if notes:
        return {**summary(scenario, result, g), "vehicle_fmu": notes}
    ws, wheels = scenario.w_static, _wheels(scenario, result)
    w0_bar_max = max(w["w0_bar_max"] for w in wheels)
    P_max, P_min = float(result.P.max()), float(result.P.min())
    s: dict[str, Any] = {"P0": scenario.P0, "w_static": ws}
    if result.n_contacts == 1:  # the one-wheel layout (keys in this order)
        s.update(w0_bar_max=w0_bar_max, **{f"w{i}_bar_max": float(np.max(wi) / ws) for i, wi in enumerate(result.w, 1)})
        s.update(P_max=P_max, P_min=P_min, contact_loss=wheels[0]["contact_loss"],
                 contact_loss_s=wheels[0]["contact_loss_s"], **_run_numbers(scenario, result))
        s.update(_gauge_summary(g, scenario))
        return s
    s.update(n_contacts=result.n_contacts, w0_bar_max=w0_bar_max, P_max=P_max, P_min=P_min,
             contact_loss=[w["contact_loss"] for w in wheels], contact_loss_s=max(w["contact_loss_s"] for w in wheels),
             wheels=wheels, **_gauge_summary(g, scenario))
    s.update(_run_numbers(scenario, result))
    return s


def _dof_names(scenario: Scenario) -> list[str]:
    spec = scenario.vehicle.spec
    return [f"w{i}" for i in range(1, scenario.n_masses + 1)] if spec is None else list(spec.dofs)


def _gauge_columns(g: GaugeSeries | None) -> list[tuple[str, np.ndarray]]:
    if g is None:
        return []
    return [(f"w_obs_{k}", w) for k, w in enumerate(g.w, start=1)] + [
        (f"M_obs_{k}", M) for k, M in enumerate(g.M, start=1)] + (
        [] if g.F_sleeper is None else [(f"F_sleeper_obs_{k}", F) for k, F in enumerate(g.F_sleeper, start=1)])


def _bay_columns(scenario: Scenario, result: SimulationResult) -> list[tuple[str, np.ndarray]]:
    """The discrete track: each wheel's position in its bay, s_bay_i [m] (0: above a sleeper)."""
    if scenario.track.track_model != TrackModel.DISCRETE:
        return []
    s = bay_positions(scenario.track.sleeper_spacing, scenario.track.bay_x0 + scenario.track.v * result.t,
                      scenario.trailing)
    return [(f"s_bay_{i}", row) for i, row in enumerate(s, start=1)]


def timeseries_csv(scenario: Scenario, result: SimulationResult, g: GaugeSeries | None = None) -> bytes:
    """One row per communication point.  One wheel: t, w0, w1..wN, P, z, the normalised
    w0_bar..wN_bar, iterations, flagged.  Several: t, P_1..P_n, w0_1..w0_n (rail deflection
    under each wheel, without the irregularity), z_1..z_n, w0_1_bar..w0_n_bar, the vehicle's
    DOFs by name, iterations, flagged.  The discrete track: s_bay_i [m], wheel i's position in
    its bay.  Gauges (x_obs): w_obs_k [m] and M_obs_k [N.m]; the discrete track adds
    F_sleeper_obs_k [N], the force through the pad of the sleeper nearest gauge k."""
    ws = scenario.w_static
    if result.n_contacts == 1:  # the one-wheel layout
        (w0,), (P,), (z,) = result.w0, result.P, result.z
        cols = [("t", result.t), ("w0", w0), *((f"w{i}", wi) for i, wi in enumerate(result.w, 1))]
        cols += [("P", P), ("z", z), ("w0_bar", w0 / ws), *((f"w{i}_bar", wi / ws) for i, wi in enumerate(result.w, 1))]
    else:
        cols = [("t", result.t)]
        for name, suffix, rows in (("P", "", result.P), ("w0", "", result.w0), ("z", "", result.z),
                                   ("w0", "_bar", result.w0 / ws)):
            cols += [(f"{name}_{i}{suffix}", row) for i, row in enumerate(rows, 1)]
        cols += list(zip(_dof_names(scenario), result.w))
    cols += _bay_columns(scenario, result)
    cols += _gauge_columns(g)
    cols += [("iterations", result.iterations), ("flagged", result.flagged.astype(int))]
    buf = io.StringIO()
    buf.write(",".join(name for name, _ in cols) + "\n")
    data = np.column_stack([c for _, c in cols])
    np.savetxt(buf, data, delimiter=",", fmt="%.17g")
    return buf.getvalue().encode()


def _plot_multi(scenario: Scenario, result: SimulationResult, g: GaugeSeries | None, plt) -> Any:
    """Several wheels: each wheel's rail deflection and contact force; the gauges' deflection
    (and bending moment) as the vehicle passes."""
    ws, P0 = scenario.w_static, scenario.P0
    rows = 3 if g is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows + 0.6), sharex=True)
    for i, (w0, P) in enumerate(zip(result.w0, result.P)):
        label = f"wheel {i + 1} (a = {scenario.trailing[i]:g} m)"
        axes[0].plot(result.t, w0 / ws, lw=0.9, label=label)
        axes[1].plot(result.t, P / P0, lw=0.8, label=label)
    axes[0].set_ylabel(r"$\bar w_{0,i}$ (rail under wheel i)")
    axes[0].set_title(f"{scenario.name}: {scenario.description}", fontsize=9)
    axes[1].set_ylabel(r"$P_i/P_0$")
    _mark_flats(axes[1], scenario, float(result.t[-1]))
    for ax in axes[:2]:
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    if g is not None:
        ax, twin = axes[2], axes[2].twinx()
        for x, w, M in zip(g.x_obs, g.w, g.M):
            ax.plot(result.t, w / ws, lw=1.0, label=f"deflection at x = {x:g} m")
            twin.plot(result.t, M / 1e3, lw=0.7, ls="--", label=f"moment at x = {x:g} m")
            for a in scenario.trailing:  # when each wheel passes the gauge
                ax.axvline((x + a) / scenario.track.v, color="0.8", lw=0.6, zorder=0)
        ax.set_ylabel(r"$w(x_{obs})/w_{static}$")
        twin.set_ylabel("M [kN m]")
        ax.legend(loc="upper left", fontsize=7)
        twin.legend(loc="upper right", fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig


def plot_png(scenario: Scenario, result: SimulationResult, g: GaugeSeries | None = None) -> bytes:
    """Panels like the paper's Fig. 7–8: normalised deflections against t, and P/P0 (each
    wheel's, and the gauges', for several wheels)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = _plot_multi(scenario, result, g, plt) if result.n_contacts > 1 or g is not None else _plot_one(
        scenario, result, plt)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def _plot_flat(scenario: Scenario, result: SimulationResult, plt) -> Any:  # noqa: ANN001
    """One wheel with a flat: P/P0 with the flat's passages marked, and the wheel's and the rail's
    motion relative to the start (a static start under gravity = "each" sits far from 0)."""
    ws = scenario.w_static
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=[3, 1.6])
    ax1.plot(result.t, result.P[0] / scenario.P0, color="k", lw=0.8)
    ax1.set_ylabel(r"$P/P_0$")
    ax1.set_title(f"{scenario.name}: {scenario.description}", fontsize=9)
    ax1.grid(alpha=0.3)
    _mark_flats(ax1, scenario, float(result.t[-1]))
    ax2.plot(result.t, (result.w0[0] - result.w0[0, 0]) / ws, label=r"$\bar w_0$ (rail)", lw=1.0)
    ax2.plot(result.t, (result.w[0] - result.w[0, 0]) / ws, label=r"$\bar w_1$ (wheel)", lw=0.8)
    ax2.set_ylabel("change from the start")
    ax2.set_xlabel("t [s]")
    ax2.legend(loc="upper right", fontsize=8, ncol=2)
    ax2.grid(alpha=0.3)
    return fig


def _plot_one(scenario: Scenario, result: SimulationResult, plt) -> Any:
    if scenario.irregularity.wheel_flats():
        return _plot_flat(scenario, result, plt)
    ws = scenario.w_static
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=[3, 1.3])
    ax1.plot(result.t, result.w0[0] / ws, label=r"$\bar w_0$ (rail)", lw=1.2)
    for i, wi in enumerate(result.w, start=1):
        ax1.plot(result.t, wi / ws, label=rf"$\bar w_{i}$", lw=0.9)
    ax1.set_ylabel("normalised deflection")
    ax1.set_title(f"{scenario.name}: {scenario.description}", fontsize=9)
    ax1.legend(loc="upper right", fontsize=8, ncol=2)
    ax1.grid(alpha=0.3)
    ax2.plot(result.t, result.P[0] / scenario.P0, color="k", lw=0.8)
    ax2.set_ylabel(r"$P/P_0$")
    ax2.set_xlabel("t [s]")
    ax2.grid(alpha=0.3)
    return fig


def flat_impact_times(scenario: Scenario, t_end: float) -> list[tuple[int, float]]:
    """(wheel, t) [s] of every passage of a wheel flat over the rail up to t_end: wheel i's
    flat meets the rail when its position v t - a_i is x0 + k 2 pi R."""
    out = []
    for i, flat in enumerate(scenario.irregularity.wheel_flats()):
        if flat is None or scenario.track.v <= 0:
            continue
        k = 0
        while (t := (flat.x0 + k * flat.circumference + scenario.trailing[i]) / scenario.track.v) <= t_end:
            out.append((i + 1, t))
            k += 1
    return out


def _mark_flats(ax, scenario: Scenario, t_end: float) -> None:  # noqa: ANN001
    times = flat_impact_times(scenario, t_end)
    for n, (wheel, t) in enumerate(times):
        ax.axvline(t, color="tab:red", lw=0.7, ls=":", zorder=0,
                   label="a wheel flat meets the rail" if n == 0 else None)
    if times:
        ax.legend(loc="upper right", fontsize=7)


def write_run(
    out_dir: str | Path, scenario: Scenario, result: SimulationResult, plot: bool = True,
    notes: dict[str, Any] | None = None, timings: dict[str, float] | None = None,
    started: float | None = None, progress: Callable[[int], None] | None = None,
    coupling_error: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write timeseries.csv, summary.json (and plot.png) into out_dir; return the summary.
    ``coupling_error`` (:mod:`wheelrail.run.coupling_error`'s estimate) goes under "coupling_error".

    ``progress`` follows the gauges' pass over the history.  With ``timings`` (the caller's
    wait so far [s]: ``resolve_s``, ``setup_s``, ``simulate_s``), the summary gets them under
    "timings" with ``postprocess_s`` (the gauges) and ``write_s`` (CSV and plot) measured here,
    and ``total_s`` since ``started`` (a ``time.perf_counter()`` value: the command's start)."""
    d = Path(out_dir)
    start = time.perf_counter()
    g = gauges(scenario, result, progress)
    post = time.perf_counter()
    csv = timeseries_csv(scenario, result, g)
    atomic_write_bytes(d / "timeseries.csv", csv)
    if plot:
        atomic_write_bytes(d / "plot.png", plot_png(scenario, result, g))
    summ = summary(scenario, result, g, notes)
    if coupling_error is not None:
        summ["coupling_error"] = coupling_error
    if timings is not None:
        now = time.perf_counter()
        summ["timings"] = {**timings, "postprocess_s": post - start, "write_s": now - post,
                           **({"total_s": now - started} if started is not None else {})}
    atomic_write_bytes(d / "summary.json", json_bytes(summ))
    return summ
