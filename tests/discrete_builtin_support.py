"""The discrete track's built-ins against the independent finite-element track (issue 22,
"Accuracy and speed to reach": the sleeper-passing steady state and the transient).

The built-in runs as shipped (``run_scenario(builtin(name), backend="direct")``: its vehicle file,
its step and duration, the ring at its defaults: 200 bays, 48 elements per bay, modes to 60 kHz).
The reference is tests/reference/discrete_fe_newmark.py (no code of the model's): a 96 m beam with
24 m absorbing ends, the same track parameters and the same 48 elements per bay (so that the
comparison checks the formulation, not the mesh), implicit Newmark at ``FE_STEP``, carrying the
built-in's wheels (masses, applied forces, Hertz constant and spacings read from its vehicle
file), placed with the run's path in the beam's middle, at the built-in's position in its bay.
Used by bench/bench_discrete_builtins.py and tests/test_discrete_builtins_fe.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.discrete_fe_newmark import FETrack, FEWheelTrack
from track_model.discrete.frequency import DEFAULT_N_EL
from wheelrail import builtin, run_scenario
from wheelrail.io.scenario_files import load_vehicle_toml

#: The built-ins the issue's targets name (the two-wheel one for each of its wheels).
NAMES = ("sleepers-wheel-v30", "sleepers-wheel-v50", "sleepers-wheel-v100", "sleepers-wheel-v50-eb",
         "sleepers-wheel-v50-midspan", "sleepers-two-wheel-v50")
TRANSIENT_NAMES = ("sleepers-wheel-v50", "sleepers-wheel-v50-midspan")
FE_N_EL = DEFAULT_N_EL  # 48: the ring's elements per bay, matched by the FE's mesh
FE_STEP = 1e-5  # s: the reference's Newmark step (its own error: against the run at FE_STEP / 2)
FE_BAYS, FE_ABSORB = 160, 24.0  # 96 m beam, 24 m absorbing zones at each end
STEADY_BAYS = 6  # the steady state: the run's last 6 bays (whole bays: the harmonics are FFT bins)
T_TRANSIENT = 0.06  # s: the transient from static equilibrium


@dataclass(frozen=True)
class Targets:
    """The issue's bounds: mean [of P], harmonics [relative], extremes [of P], peak-to-peak
    [relative] by rail, the transient's extremes [of P] and their times [s]."""

    mean: float = 1e-4
    harmonic: float = 0.01
    extreme: float = 3e-3
    p2p_timoshenko: float = 0.03
    p2p_euler_bernoulli: float = 0.01
    transient: float = 2e-3
    transient_time: float = 2e-4


TARGETS = Targets()


def run_builtin(name: str) -> tuple[object, np.ndarray]:
    """The built-in as shipped, direct backend: (scenario, P [N] (n_wheels, n_steps) at t = h..tend)."""
    s = builtin(name)
    r = run_scenario(s, backend="direct").result
    return s, np.asarray(r.P)[:, 1:]


def _wheels(s) -> tuple[float, float, float]:  # noqa: ANN001
    """(mass [kg], applied force [N], C_H [N/m^1.5]) of the built-in's wheels; refused unless its
    vehicle file is what the FE carries: independent equal masses, no suspension."""
    spec = load_vehicle_toml(s.vehicle.vehicle_file)
    M = np.asarray(spec.M)
    wheels = spec.wheels or (spec.wheel,)
    if (np.any(np.asarray(spec.K)) or np.any(np.asarray(spec.C)) or np.any(M != np.diag(np.diag(M)))
            or len(wheels) != M.shape[0] or spec.G is None or len(set(spec.G)) != 1 or len(set(np.diag(M))) != 1):
        raise ValueError(f"`vehicle_file` must be equal independent wheels for the FE track, got {spec.name}")
    return float(M[0, 0]), float(spec.G[0]), float(s.contact.C_H)


def fe_track(s) -> FETrack:  # noqa: ANN001
    p = s.track.discrete
    return FETrack(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.k_p, p.c_p, p.m_s,
                   p.k_b, p.c_b, n_bays=FE_BAYS, n_el=FE_N_EL, absorb=FE_ABSORB)


def run_fe(s, h_fe: float = FE_STEP) -> np.ndarray:  # noqa: ANN001
    """The FE track's P [N] (n_wheels, n_steps) at its steps t = h_fe..tend; h_fe must divide
    the built-in's step (the extremes are compared at the built-in's steps)."""
    m, F, C_H = _wheels(s)
    d, v, h = s.track.sleeper_spacing, s.track.v, s.run.step
    ratio = round(h / h_fe)
    if not np.isclose(ratio * h_fe, h, rtol=1e-12, atol=0.0):
        raise ValueError(f"`h_fe` must divide the built-in's step {h} s, got {h_fe}")
    trailing = np.asarray(s.trailing)
    n_model = round(s.run.tend / h)
    travel = v * s.run.tend
    front = round((FE_BAYS * d + trailing[-1] - travel) / 2.0 / d) * d + s.track.bay_x0  # the path centred
    fe = FEWheelTrack(fe_track(s), h_fe)
    return fe.run_wheels(front - trailing, v, m, F, C_H, n_model * ratio)


def steady(P: np.ndarray, v: float, d: float, h: float, every: int = 1) -> dict[str, float]:
    """Over the last STEADY_BAYS bays of one wheel's P [N] at t = h, 2h, ..: mean and the
    amplitudes of the harmonics at n v/d, n = 1..3 [N] from every sample (sub-sampling would
    alias P's element-passing harmonics at k v/(d/n_el) onto them: 0.8 N on the mean from 5e-6 s
    to 2e-5 s), max, min and peak-to-peak at every `every`-th step (the built-in's steps)."""
    per = d / (v * h)
    if abs(per - round(per)) > 1e-9:
        raise ValueError(f"`h` must divide a bay's passing time {d / v} s, got {h}")
    last = P[-STEADY_BAYS * round(per):]
    spectrum = np.abs(np.fft.rfft(last)) * 2.0 / last.size
    grid = last[every - 1::every]  # the window ends at tend, a step of the built-in's
    out = {"mean": float(last.mean()), "max": float(grid.max()), "min": float(grid.min()), "p2p": float(np.ptp(grid))}
    out.update({f"harmonic {n}": float(spectrum[STEADY_BAYS * n]) for n in (1, 2, 3)})
    return out


def transient(P: np.ndarray, h: float, every: int = 1) -> dict[str, float]:
    """P's extremes [N] over the first T_TRANSIENT and their times [s], at every `every`-th
    sample of P at t = h, 2h, ..."""
    first = P[every - 1:round(T_TRANSIENT / h):every]
    i, j = int(np.argmax(first)), int(np.argmin(first))
    return {"max": float(first[i]), "t_max": (i + 1) * every * h, "min": float(first[j]),
            "t_min": (j + 1) * every * h}


@dataclass(frozen=True)
class Check:
    """One target: the model's value, the FE's, the measure compared with the bound, and (when
    the FE was also run at another step) the same measure between that run and the FE's."""

    name: str
    wheel: int
    quantity: str
    model: float
    fe: float
    measured: float
    target: float
    unit: str
    fe_step: float | None = None

    @property
    def met(self) -> bool:
        return abs(self.measured) <= self.target


def _measures(s, wheel: int, a: dict, b: dict, kind: str) -> list[tuple[str, float, float, float, float, str]]:  # noqa: ANN001
    """(quantity, model, FE, measure, target, unit) rows of one wheel."""
    P0, t = s.P0, TARGETS
    if kind == "transient":
        return [("transient max", a["max"], b["max"], (a["max"] - b["max"]) / P0, t.transient, "P"),
                ("t of the max", a["t_max"], b["t_max"], a["t_max"] - b["t_max"], t.transient_time, "s"),
                ("transient min", a["min"], b["min"], (a["min"] - b["min"]) / P0, t.transient, "P"),
                ("t of the min", a["t_min"], b["t_min"], a["t_min"] - b["t_min"], t.transient_time, "s")]
    p2p = t.p2p_timoshenko if s.track.discrete.timoshenko else t.p2p_euler_bernoulli
    rows = [("mean - P", a["mean"] - P0, b["mean"] - P0, (a["mean"] - P0) / P0, t.mean, "P")]
    rows += [(f"harmonic {n}", a[f"harmonic {n}"], b[f"harmonic {n}"],
              a[f"harmonic {n}"] / b[f"harmonic {n}"] - 1.0, t.harmonic, "rel") for n in (1, 2, 3)]
    rows += [(key, a[key], b[key], (a[key] - b[key]) / P0, t.extreme, "P") for key in ("max", "min")]
    rows.append(("peak-to-peak", a["p2p"], b["p2p"], a["p2p"] / b["p2p"] - 1.0, p2p, "rel"))
    return rows


def checks(s, model: np.ndarray, fe: tuple[np.ndarray, float],  # noqa: ANN001
           fe_other: tuple[np.ndarray, float] | None = None) -> list[Check]:
    """Every target of the built-in s for each wheel: the model's P (n_wheels, n_steps) at its
    steps, the FE's (P, its step); fe_other, the FE at another step, gives each measure's FE-step
    column (fe_other measured against fe as the model is)."""
    v, d, h = s.track.v, s.track.sleeper_spacing, s.run.step
    kinds = ["steady"] + (["transient"] if s.name in TRANSIENT_NAMES else [])

    def pick(kind: str, P: np.ndarray, h_run: float) -> dict[str, float]:
        every = round(h / h_run)
        return steady(P, v, d, h_run, every) if kind == "steady" else transient(P, h_run, every)

    out = []
    for wheel in range(model.shape[0]):
        for kind in kinds:
            a, b = pick(kind, model[wheel], h), pick(kind, fe[0][wheel], fe[1])
            other = None if fe_other is None else _measures(s, wheel, pick(kind, fe_other[0][wheel], fe_other[1]),
                                                            b, kind)
            for k, (q, va, vb, meas, target, unit) in enumerate(_measures(s, wheel, a, b, kind)):
                # the other FE run measured against the FE (the mean: against each other, not 100 kN)
                step = None if other is None else other[k][3] if k else (other[k][1] - vb) / s.P0
                out.append(Check(s.name, wheel + 1, q, va, vb, meas, target, unit, step))
    return out
