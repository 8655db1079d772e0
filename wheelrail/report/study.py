"""Parameter study of the report (issue 6, point 4): which variant of the Fig. 7c/8c
setup loses contact on the corrugation, and by how much the rail deflection rises.

Every variant changes one thing of the paper's Fig. 7c (undamped) and Fig. 8c (damped)
cases and runs with both track models: the corrugation wavelength, its depth e, the sign
of z (as printed, z <= 0, raises the rail; flipped, a dip, through a sampled profile),
the gravity convention and the initial state.  The model itself is never changed.
Variants changing the smooth-rail transient (gravity, initial) get their own smooth run
as reference for the rise.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .cases import (
    DAMPING_FIGURE, TRACK_MODELS, Case, Failure, Series, paper_scenario, report_case, run_cases, step_for_wavelength,
)
from .metrics import contact_loss, corrugation_effect, corrugation_window
from ..io.scenario_files import replaced
from ..model.scenario import Scenario

log = logging.getLogger(__name__)

#: Wavelengths [m]; the issue asks for at least 1, 0.5, 0.2 and 0.1 m.  The resonance
#: wavelengths of both track models (wheelrail.report.linear.resonance) are added at run time.
WAVELENGTHS = (5.0, 2.0, 1.0, 0.5, 0.2, 0.1)
#: Depths [m]: the paper's 0.35 mm doubled five times.
DEPTHS = (0.35e-3, 0.7e-3, 1.4e-3, 2.8e-3, 5.6e-3, 11.2e-3)
#: Iteration limit of the study's runs: impacts after a loss of contact against the stiff
#: quasi-static loop need up to ~120 iterations at a step (the default 50 stops some deep-
#: corrugation runs); on converged steps the limit changes nothing.
STUDY_MAX_ITERATIONS = 500
#: Profile sampling for the flipped sign: points per wavelength (linear interpolation error
#: (2 pi / n)^2 / 8 ~ 3e-5 of e).
PROFILE_POINTS = 400
#: Bisection rounds for the smallest depth that loses contact (full, quick).
BISECTION_ROUNDS = (5, 3)


@dataclass(frozen=True)
class StudySettings:
    base_step: float  # [s] step of runs whose wavelength is >= 1 m
    points_per_period: int  # steps per corrugation period for short wavelengths
    profile_dir: Path  # where the flipped-sign profiles are written
    wavelengths: tuple[float, ...] = WAVELENGTHS
    depths: tuple[float, ...] = DEPTHS
    bisection_rounds: int = BISECTION_ROUNDS[0]
    workers: int = 2


def base_scenario(track_model: str, damping: str, step: float) -> Scenario:
    """Fig. 7c (undamped) or 8c (damped) with ``track_model`` at ``step``."""
    name = f"paper-fig{DAMPING_FIGURE[damping]}c"
    return paper_scenario(name, track_model).replace(step=step, max_iterations=STUDY_MAX_ITERATIONS)


def write_profile(path: Path, scenario: Scenario, sign: float) -> Path:
    """CSV of sign * (e/2)(1 - cos(2 pi x / wavelength)) on [x_z1, x_z2] (sign = -1 is Eq.
    18 as printed, +1 the flipped sign: a dip in the rail)."""
    irr = scenario.irregularity
    n = max(2, int(round((irr.x_z2 - irr.x_z1) / irr.wavelength * PROFILE_POINTS)) + 1)
    x = np.linspace(irr.x_z1, irr.x_z2, n)
    z = sign * 0.5 * irr.e * (1.0 - np.cos(2.0 * np.pi * x / irr.wavelength))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", header="x [m], z [m]", fmt="%.12g")
    return path


def _variants(st: StudySettings) -> list[tuple[str, Any, dict, dict | None]]:
    """(dimension, value, changes to the corrugated base, changes to the smooth base or
    None to use the paper's smooth run)."""
    out: list[tuple[str, Any, dict, dict | None]] = []
    for lam in st.wavelengths:
        out.append(("wavelength", lam, {"wavelength": lam}, None))
    for e in st.depths:
        out.append(("depth", e, {"e": e}, None))
    for label, sign in (("printed-profile", -1.0), ("flipped", +1.0)):
        path = st.profile_dir / f"corrugation-{label}.csv"
        out.append(("sign", label, {"irregularity": "profile", "profile_file": str(path), "_sign": sign}, None))
    out.append(("gravity", "each", {"gravity": "each"}, {"gravity": "each"}))
    out.append(("initial", "static", {"initial": "static"}, {"initial": "static"}))
    return out


def study_cases(st: StudySettings) -> tuple[list[Case], list[dict]]:
    """The study's cases and one descriptor per corrugated variant."""
    cases: dict[Scenario, Case] = {}  # one run per distinct scenario
    rows: list[dict] = []

    def add(key: str, scenario: Scenario) -> str:
        return cases.setdefault(scenario, report_case(key, scenario)).case_id

    for track in TRACK_MODELS:
        for damping in DAMPING_FIGURE:
            for dim, value, changes, smooth_changes in _variants(st):
                ch = dict(changes)
                sign = ch.pop("_sign", None)
                lam = ch.get("wavelength", 1.0)
                base0 = base_scenario(track, damping, st.base_step)
                base = base0.replace(step=step_for_wavelength(base0.track.v, lam, st.base_step, st.points_per_period))
                if sign is not None:  # the scenario reads its profile when built
                    write_profile(Path(ch["profile_file"]), base, sign)
                scen = replaced(base, **ch)  # a profile_file: read
                key = f"study/{dim}={value}/{track}/{damping}"
                # the smooth rail has no short-wave content: its base-step run, interpolated
                # onto a finer grid (corrugation_effect), serves every wavelength
                smooth_key = f"smooth/{track}/{damping}"
                smooth = base0.replace(irregularity="none")
                if smooth_changes:
                    smooth_key = f"smooth/{dim}={value}/{track}/{damping}"
                    smooth = smooth.replace(**smooth_changes)
                rows.append({"dimension": dim, "value": value, "track_model": track, "damping": damping,
                             "key": add(key, scen), "smooth_key": add(smooth_key, smooth)})
    return list(cases.values()), rows


def study_row(desc: Mapping[str, Any], results: Mapping[str, Series | Failure]) -> dict[str, Any]:
    c, s = results[desc["key"]], results[desc["smooth_key"]]
    row = {k: desc[k] for k in ("dimension", "value", "track_model", "damping")}
    if isinstance(c, Failure) or isinstance(s, Failure):
        msg = c.message if isinstance(c, Failure) else s.message  # type: ignore[union-attr]
        row.update(status="failed", message=msg, contact_loss=None)
        return row
    m = corrugation_effect(s, c)
    row.update(status="ok", step=c.scenario.run.step,
               frequency_hz=c.scenario.track.v / c.scenario.irregularity.wavelength,
               flagged_steps=c.flagged, iterations_max=c.iterations_max, **m)
    return row


def critical_depths(st: StudySettings, rows: list[dict]) -> list[dict]:
    """The smallest depth (wavelength 1 m) that loses contact on W, per track model and
    damping: bracketed by the depth grid, then refined by geometric bisection (assuming the
    loss is monotonic in e between the bracketing grid points)."""
    chains: list[dict] = []
    for track in TRACK_MODELS:
        for damping in DAMPING_FIGURE:
            grid = sorted((r["value"], r["contact_loss"]) for r in rows
                          if r["dimension"] == "depth" and r["track_model"] == track and r["damping"] == damping)
            lo = max((e for e, lost in grid if lost is False), default=None)
            hi = min((e for e, lost in grid if lost and (lo is None or e > lo)), default=None)
            chains.append({"track_model": track, "damping": damping, "lo": lo, "hi": hi, "rounds": 0})
    for _ in range(st.bisection_rounds):
        live = [c for c in chains if c["lo"] is not None and c["hi"] is not None]
        if not live:
            break
        cases = []
        for c in live:
            mid = math.sqrt(c["lo"] * c["hi"])
            base = base_scenario(c["track_model"], c["damping"], st.base_step)
            cases.append(report_case(f"bisect/{c['track_model']}/{c['damping']}/e={mid:.6g}", base.replace(e=mid)))
        results = run_cases(cases, st.workers)
        for c, case in zip(live, cases):
            res = results[case.case_id]
            if isinstance(res, Failure):
                log.warning("bisection run %s failed: %s", case.case_id, res.message)
                c["lo"] = c["hi"] = None
                continue
            lost = contact_loss(res, *corrugation_window(res)).lost
            c["hi" if lost else "lo"] = case.scenario["e"]
            c["rounds"] += 1
    return [{"track_model": c["track_model"], "damping": c["damping"],
             "e_lo_mm": None if c["lo"] is None else c["lo"] * 1e3,
             "e_hi_mm": None if c["hi"] is None else c["hi"] * 1e3, "rounds": c["rounds"]} for c in chains]


def reproducing_variants(rows: list[dict]) -> list[dict]:
    """Variants that lose contact on W with both the undamped and the damped oscillator."""
    out = []
    for track in TRACK_MODELS:
        keyed: dict[tuple[str, Any], dict[str, dict]] = {}
        for r in rows:
            if r["track_model"] == track:
                keyed.setdefault((r["dimension"], r["value"]), {})[r["damping"]] = r
        for (dim, value), by in keyed.items():
            if all(by.get(d, {}).get("contact_loss") for d in DAMPING_FIGURE):
                out.append({"track_model": track, "dimension": dim, "value": value,
                            "rise_pct": {d: by[d]["rise_pct"] for d in DAMPING_FIGURE},
                            "rise_over_static_pct": {d: by[d]["rise_over_static_pct"] for d in DAMPING_FIGURE},
                            "contact_loss_s": {d: by[d]["contact_loss_s"] for d in DAMPING_FIGURE}})
    return out
