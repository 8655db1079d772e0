"""Cases of the paper report: a scenario under a key, run in worker processes.

Each case runs with the in-process ("direct") backend and comes back as a compact
:class:`Series` (the time series the report needs, plus run statistics) or, if the run
raised, as a :class:`Failure` holding the message (exceptions such as ConvergenceError
are not sent across processes: not every exception pickles).
"""
from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from .runner import run_scenario
from .scenario import Scenario, builtin

log = logging.getLogger(__name__)

#: The paper's figures: (figure, panel) -> built-in name of the quasi-static version; the
#: dynamic-track twin is the same name + "-dynamic" (Fig. 5: "paper-fig5" is dynamic).
PAPER_PANELS: dict[tuple[str, str], str] = {
    (fig, panel): f"paper-fig{fig}{panel}" for fig in ("7", "8") for panel in ("a", "b", "c")
}
TRACK_MODELS = ("quasi-static", "dynamic")
#: Fig. 7 is the undamped oscillator, Fig. 8 the damped one.
DAMPING_FIGURE = {"undamped": "7", "damped": "8"}
#: ``--quick`` multiplies every built-in's step by this: the default 8e-5 s becomes 2e-4 s
#: (0.6 s in 3000 steps), the 2.5e-5 s of the dynamic track's permanent contact 6.25e-5 s.
QUICK_FACTOR = 2.5
#: Communication step of ``--quick`` for the default step 8e-5 s [s].
QUICK_STEP = 2e-4
#: Relative cost of a dynamic-track step against a quasi-static one (measured, ~2x), used
#: only to start the longest cases first.
_DYNAMIC_COST = 2.0


@dataclass(frozen=True)
class Case:
    """One run of the report: ``key`` names it, ``scenario`` says everything else."""

    key: str
    scenario: Scenario

    @property
    def cost(self) -> float:
        steps = self.scenario.tend / self.scenario.step
        return steps * (_DYNAMIC_COST if self.scenario.track_model == "dynamic" else 1.0)


@dataclass(frozen=True)
class Series:
    """What the report keeps of a run (SI units; w is n_masses x n_points)."""

    key: str
    scenario: Scenario
    t: np.ndarray
    w0: np.ndarray
    P: np.ndarray
    z: np.ndarray
    w: np.ndarray
    wall_s: float
    iterations_mean: float
    iterations_max: int
    flagged: int

    @property
    def w_static(self) -> float:
        """The paper's normalisation P0 I(v)/2pi [m] (m1 g I/2pi for Fig. 5)."""
        return self.scenario.w_static

    @property
    def P0(self) -> float:
        return self.scenario.P0


@dataclass(frozen=True)
class Failure:
    """A case whose run raised; ``message`` is the exception's one-line text."""

    key: str
    scenario: Scenario
    message: str


def paper_scenario(name: str, track_model: str, step_factor: float = 1.0) -> Scenario:
    """The built-in ``name`` (a quasi-static name) for ``track_model``, its step times
    ``step_factor``."""
    if track_model not in TRACK_MODELS:
        raise ValueError(f"`track_model` must be one of {TRACK_MODELS}, got {track_model!r}")
    if name == "paper-fig5":
        full = "paper-fig5" if track_model == "dynamic" else "paper-fig5-quasistatic"
    else:
        full = name if track_model == "quasi-static" else f"{name}-dynamic"
    s = builtin(full)
    if s.track_model != track_model:  # the built-ins say it; guard against a renamed file
        raise ValueError(f"built-in {full!r} has track_model {s.track_model!r}, expected {track_model!r}")
    return s if step_factor == 1.0 else s.replace(step=s.step * step_factor)


def paper_key(name: str, track_model: str) -> str:
    """Case key of a paper figure panel, e.g. ``fig7c/dynamic``."""
    return f"{name.removeprefix('paper-')}/{track_model}"


def paper_cases(step_factor: float = 1.0) -> list[Case]:
    """Fig. 5 and Figs. 7a-8c, each with both track models (14 cases)."""
    names = ["paper-fig5"] + list(PAPER_PANELS.values())
    return [
        Case(paper_key(n, tm), paper_scenario(n, tm, step_factor)) for n in names for tm in TRACK_MODELS
    ]


def _series(key: str, scenario: Scenario) -> Series:
    r = run_scenario(scenario, backend="direct").result
    it = r.iterations[1:]
    return Series(
        key=key,
        scenario=scenario,
        t=r.t,
        w0=r.w0,
        P=r.P,
        z=r.z,
        w=r.w,
        wall_s=float(r.wall_s),
        iterations_mean=float(np.mean(it)) if it.size else 0.0,
        iterations_max=int(np.max(it)) if it.size else 0,
        flagged=int(r.flagged.sum()),
    )


def run_case(case: Case) -> Series | Failure:
    """Run one case in this process; a raised error comes back as a :class:`Failure`."""
    try:
        return _series(case.key, case.scenario)
    except Exception as exc:  # noqa: BLE001 - reported per case, the report goes on
        return Failure(case.key, case.scenario, f"{type(exc).__name__}: {exc}")


def run_cases(cases: Iterable[Case], workers: int = 2) -> dict[str, Series | Failure]:
    """Run ``cases`` on ``workers`` processes (1: in this process), longest first."""
    todo = sorted(cases, key=lambda c: -c.cost)
    keys = [c.key for c in todo]
    if len(set(keys)) != len(keys):
        raise ValueError("case keys must be unique")
    if workers <= 1 or len(todo) <= 1:
        results = [run_case(c) for c in todo]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(run_case, todo))
    out: dict[str, Series | Failure] = {}
    for res in results:
        if isinstance(res, Failure):
            log.warning("case %s failed: %s", res.key, res.message)
        out[res.key] = res
    return out


def require(results: Mapping[str, Series | Failure], key: str) -> Series:
    """The series of ``key``; a failed paper case is an error of the whole report."""
    res = results[key]
    if isinstance(res, Failure):
        raise RuntimeError(f"report case {key} failed: {res.message}")
    return res


def step_for_wavelength(v: float, wavelength: float, base_step: float, points_per_period: int) -> float:
    """The largest step of a ladder that divides 0.6 s, is <= ``base_step`` and resolves
    the corrugation's period wavelength/v [s] with >= ``points_per_period`` steps."""
    target = min(base_step, wavelength / v / points_per_period)
    for h in (2e-4, 1e-4, 8e-5, 5e-5, 4e-5, 2.5e-5, 2e-5, 1e-5, 5e-6, 2.5e-6, 1e-6):
        if h <= target * (1.0 + 1e-12):
            return h
    raise ValueError(f"wavelength {wavelength} m at v = {v} m/s needs a step below 1e-6 s")
