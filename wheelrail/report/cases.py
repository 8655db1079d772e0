"""Cases of the paper report: a scenario under a key, run like a sweep's cases.

Each case is a :class:`wheelrail.sweep.cases.Case` (its id is the report's key) run with
the in-process ("direct") backend by the sweep's case runner on the sweep's executor (a
local Dask cluster), and comes back as a compact :class:`Series` (the time series the
report needs, plus run statistics) or, if the run failed, as a :class:`Failure` holding the
message.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..model.choices import Backend, TrackModel
from ..model.scenario import Scenario
from ..io.scenario_files import builtin, from_dict
from ..sweep.cases import Case, run_case_series
from ..sweep.executor import ClusterOptions, connect, run_cases as run_on_cluster

log = logging.getLogger(__name__)

#: The paper's figures: (figure, panel) -> built-in name of the quasi-static version; the
#: dynamic-track twin is the same name + "-dynamic" (Fig. 5: "paper-fig5" is dynamic).
PAPER_PANELS: dict[tuple[str, str], str] = {
    (fig, panel): f"paper-fig{fig}{panel}" for fig in ("7", "8") for panel in ("a", "b", "c")
}
TRACK_MODELS = (TrackModel.QUASI_STATIC.value, TrackModel.DYNAMIC.value)  # the paper's two tracks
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


def report_case(key: str, scenario: Scenario) -> Case:
    """The case ``key`` of the report: ``scenario`` with the in-process backend."""
    return Case(key, (), scenario.replace(backend=Backend.DIRECT).to_dict())


def cost(case: Case) -> float:
    """Relative cost of a case (steps, a dynamic-track step counting double), to start the
    longest cases first."""
    s = case.scenario
    return s["tend"] / s["step"] * (_DYNAMIC_COST if s["track_model"] == TrackModel.DYNAMIC else 1.0)


@dataclass(frozen=True)
class Series:
    """What the report keeps of a run of one wheel (SI units; w0, P, z that wheel's, w is
    n_masses x n_points)."""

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
    if s.track.track_model != track_model:  # the built-ins say it; guard against a renamed file
        raise ValueError(f"built-in {full!r} has track_model {s.track.track_model!r}, expected {track_model!r}")
    return s if step_factor == 1.0 else s.replace(step=s.run.step * step_factor)


def paper_key(name: str, track_model: str) -> str:
    """Case key of a paper figure panel, e.g. ``fig7c/dynamic``."""
    return f"{name.removeprefix('paper-')}/{track_model}"


def paper_cases(step_factor: float = 1.0) -> list[Case]:
    """Fig. 5 and Figs. 7a-8c, each with both track models (14 cases)."""
    names = ["paper-fig5"] + list(PAPER_PANELS.values())
    return [
        report_case(paper_key(n, tm), paper_scenario(n, tm, step_factor)) for n in names for tm in TRACK_MODELS
    ]


def _result(case: Case, record: Mapping) -> Series | Failure:
    scenario = from_dict(case.scenario)
    if record["status"] == "error":
        return Failure(case.case_id, scenario, record["error"])
    mean, largest = record["iterations_mean"], record["iterations_max"]
    return Series(
        key=case.case_id, scenario=scenario, t=record["t"], w0=record["w0"][0], P=record["P"][0], z=record["z"][0],
        w=record["w"], wall_s=float(record["wall_s"]), iterations_mean=float(mean), iterations_max=int(largest),
        flagged=int(record["flagged_steps"]),
    )


def run_cases(cases: Iterable[Case], workers: int = 2) -> dict[str, Series | Failure]:
    """Run ``cases`` on a local cluster of ``workers`` processes, longest first."""
    todo: Sequence[Case] = sorted(cases, key=cost, reverse=True)
    keys = [c.case_id for c in todo]
    if len(set(keys)) != len(keys):
        raise ValueError("case keys must be unique")
    out: dict[str, Series | Failure] = {}

    def on_done(batch: Sequence[tuple[Case, Mapping]]) -> None:
        for case, record in batch:
            res = _result(case, record)
            if isinstance(res, Failure):
                log.warning("case %s failed: %s", res.key, res.message)
            out[case.case_id] = res

    if todo:
        with connect(ClusterOptions(workers=workers, retries=0), len(todo)) as client:
            run_on_cluster(client, todo, on_done, run_case_series, retries=0)
    return {k: out[k] for k in keys}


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
