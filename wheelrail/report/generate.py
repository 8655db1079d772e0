"""``wheelrail report``: reproduce the paper's Figs. 5, 7a-c and 8a-c with both track
models, set its quantitative claims beside ours, and study which setup loses contact.

Writes into ``out_dir``: the figures (PNG and SVG), ``paper-reproduction.md`` and
``claims.json``.  Every run uses the direct backend in up to ``workers`` processes; Fig. 7c
is also run through the FMUs, alone, for the run time (the FMU build is not timed).
"""
from __future__ import annotations

import json
import logging
import math
import platform
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..atomic import atomic_write_bytes
from ..model.scenario import Scenario
from ..io.scenario_files import from_dict
from .finite_beam import fig5_normalised
from .cases import (
    DAMPING_FIGURE, QUICK_FACTOR, QUICK_STEP, TRACK_MODELS, Series, paper_cases, paper_key, paper_scenario, require,
    run_cases,
)
from .claims import paper_claims
from .study import (
    BISECTION_ROUNDS, STUDY_MAX_ITERATIONS, WAVELENGTHS, StudySettings, critical_depths, study_cases, study_row,
)
from . import figures as figs
from . import linear as lin

log = logging.getLogger(__name__)

#: Steps per corrugation period in the study's short-wavelength runs (full, quick).
POINTS_PER_PERIOD = (32, 10)


@dataclass(frozen=True)
class ReportConfig:
    out_dir: Path
    quick: bool = False
    workers: int = 2


def _fig5_reference(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, w0_bar, w1_bar) of the independent finite-beam reference (:mod:`.finite_beam`)."""
    return fig5_normalised(scenario.track.params, v=scenario.track.v, m1=scenario.vehicle.m[0], g=scenario.vehicle.g,
                           k1=scenario.contact.k_c, t_end=scenario.run.tend)


def _time_fmu(series: Series) -> dict[str, float]:
    """Run ``series``' scenario through the FMUs (built beforehand, not timed)."""
    from ..host.cache import ensure_fmus
    from ..run import run_scenario

    s = series.scenario
    track, _ = ensure_fmus(s)
    start = time.perf_counter()
    run = run_scenario(s, backend="fmu", fmu_dir=track.parent)
    total = time.perf_counter() - start
    start = time.perf_counter()
    run_scenario(s, backend="direct")  # timed alone, like the FMU run (the pool's runs share the cores)
    direct = time.perf_counter() - start
    r = run.result
    diff = max(float(np.max(np.abs(r.w0[0] - series.w0))), float(np.max(np.abs(r.P[0] - series.P))) * s.w_static / s.P0)
    return {"fmu_total_s": total, "fmu_loop_s": float(r.wall_s), "direct_s": direct,
            "direct_pool_loop_s": series.wall_s, "steps": int(r.t.size - 1), "step_s": s.run.step,
            "fmu_vs_direct_max_abs_diff_bar": diff / s.w_static}


def _linear_analysis(wavelengths: tuple[float, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {"resonance": [], "estimate": []}
    for tm in TRACK_MODELS:
        for damping, fig in DAMPING_FIGURE.items():
            s = paper_scenario(f"paper-fig{fig}c", tm)
            out["resonance"].append({"track_model": tm, "damping": damping, **lin.resonance(s)})
            for lam in wavelengths:
                out["estimate"].append({"track_model": tm, "damping": damping, **lin.harmonic_estimate(s, lam)})
    s = paper_scenario("paper-fig8c", "quasi-static")
    out["hertz_stiffness_N_per_m"] = lin.hertz_stiffness(s)
    out["alpha0_m_per_N"] = s.w_static / s.P0
    out["hertz_over_track_compliance"] = 1.0 / (lin.hertz_stiffness(s) * s.w_static / s.P0)
    return out


def _study_wavelengths() -> tuple[float, ...]:
    """The fixed grid plus, for each track model, the resonance wavelength of the damped
    vehicle rounded to fit a whole number of times into the corrugation [x_z1, x_z2]: Eq. 18
    is cut off, not tapered, so any other wavelength makes z jump at the ends, and a jump in
    the rail surface alone unloads the wheel on the dynamic track."""
    s = paper_scenario("paper-fig8c", "quasi-static")
    length = s.irregularity.x_z2 - s.irregularity.x_z1
    extra = []
    for tm in TRACK_MODELS:
        lam = lin.resonance(paper_scenario("paper-fig8c", tm))["wavelength_m"]
        extra.append(length / max(1, round(length / lam)))
    return tuple(sorted(set(WAVELENGTHS) | set(extra), reverse=True))


def _figures(out: Path, results: Mapping[str, Any], ref, study: Mapping[str, Any]) -> list[str]:  # noqa: ANN001
    paths = []
    dyn5 = require(results, paper_key("paper-fig5", "dynamic"))
    qs5 = require(results, paper_key("paper-fig5", "quasi-static"))
    paths += figs.save(figs.fig5(dyn5, qs5, ref), out, "fig5")
    cf: dict[tuple[str, str, str], Series] = {}
    for tm in TRACK_MODELS:
        for damping, fig in DAMPING_FIGURE.items():
            panels = {p: require(results, paper_key(f"paper-fig{fig}{p}", tm)) for p in "abc"}
            paths += figs.save(figs.fig78(fig, tm, panels), out, f"fig{fig}-{tm}")
            cf.update({(damping, tm, p): panels[p] for p in "bc"})
    paths += figs.save(figs.contact_force(cf), out, "contact-force")
    rows = study["rows"]
    paths += figs.save(figs.study_sweep(rows, "wavelength", "corrugation wavelength [m]"), out, "study-wavelength")
    paths += figs.save(figs.study_sweep(rows, "depth", "corrugation depth e [mm]", scale=1e3), out, "study-depth")
    f = np.geomspace(5.0, 5000.0, 1500)
    curves = {}
    for tm in TRACK_MODELS:
        for damping, fig in DAMPING_FIGURE.items():
            s = paper_scenario(f"paper-fig{fig}c", tm)
            curves[(tm, damping)] = 0.5 * s.irregularity.e * lin.transfer_curve(s, f) / s.P0
    marks = [100.0 / lam for lam in study["wavelengths"]]
    paths += figs.save(figs.study_transfer(curves, f, marks), out, "study-transfer")
    return [p.name for p in paths]


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def generate_report(config: ReportConfig) -> dict[str, Any]:
    """Run everything, write the report into config.out_dir, return the claims."""
    from .markdown import render

    start = time.perf_counter()
    out = Path(config.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    step = QUICK_STEP if config.quick else paper_scenario("paper-fig7c", "quasi-static").run.step
    wavelengths = _study_wavelengths()
    with tempfile.TemporaryDirectory(prefix="wheelrail-report-") as tmp:
        st = StudySettings(base_step=step, points_per_period=POINTS_PER_PERIOD[config.quick],
                           profile_dir=Path(tmp), wavelengths=wavelengths,
                           bisection_rounds=BISECTION_ROUNDS[config.quick], workers=config.workers)
        cases = paper_cases(QUICK_FACTOR if config.quick else 1.0)
        s_cases, descs = study_cases(st)
        log.info("report: %d paper runs, %d study runs", len(cases), len(s_cases))
        ref = _fig5_reference(from_dict(cases[0].scenario))
        results = run_cases(cases + s_cases, config.workers)
        rows = [study_row(d, results) for d in descs]
        study = {"rows": rows, "critical_depth": critical_depths(st, rows), "runs": len(s_cases),
                 "wavelengths": list(wavelengths), "max_iterations": STUDY_MAX_ITERATIONS,
                 "points_per_period": st.points_per_period}
    timing = {"quasi-static": _time_fmu(require(results, paper_key("paper-fig7c", "quasi-static"))),
              "dynamic": _time_fmu(require(results, paper_key("paper-fig7c", "dynamic")))}
    lin_data = _linear_analysis(wavelengths)
    claims = paper_claims(results, ref, study, lin_data, timing)
    claims["settings"] = {"quick": config.quick, "step_s": step, "step_factor": QUICK_FACTOR if config.quick else 1.0,
                          "workers": config.workers, "cpu": _cpu_name(), "python": platform.python_version()}
    claims["figures"] = _figures(out, results, ref, study)
    claims["settings"]["report_wall_s"] = time.perf_counter() - start
    claims = _jsonable(claims)
    atomic_write_bytes(out / "claims.json", (json.dumps(claims, indent=1, allow_nan=False) + "\n").encode())
    atomic_write_bytes(out / "paper-reproduction.md", render(claims).encode())
    log.info("report written to %s in %.0f s", out, claims["settings"]["report_wall_s"])
    return claims


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()}, {_cores()} cores"
    except OSError:
        pass
    return f"{platform.processor() or platform.machine()}, {_cores()} cores"


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
