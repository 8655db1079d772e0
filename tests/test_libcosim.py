"""libcosim (Open Simulation Platform, ``libcosimpy``) as a third-party host of Track.fmu
and Vehicle.fmu: two slaves, P and u_rail connected, libcosim's fixed-step algorithm.

That algorithm is an explicit (Jacobi) master: one exchange per step, no iteration.

* paper-fig8b-dynamic (the dynamic track: its compliance over one step is tiny, the loop is
  weak): libcosim converges to wheelrail's iterating master at first order in the step.
* paper-fig8b (the quasi-static Hertz case, loop gain k_H alpha(0) ~ 77): libcosim's
  values are wildly wrong at every step tried, however small.

docs/interop.md explains both and lists the measured numbers.
"""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

from wheelrail.cosim.component import InputMode  # noqa: E402
from libcosim_support import run_track_vehicle  # noqa: E402
from track_model.receptance import alpha0  # noqa: E402
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters  # noqa: E402
from wheelrail.run import run_scenario  # noqa: E402
from wheelrail.model.scenario import Scenario
from wheelrail.io.scenario_files import builtin  # noqa: E402

#: First part of paper-fig8b-dynamic: the rise to the first force peak (t ~ 0.024 s) and
#: the start of the unloading; long enough to show the coupling error, short enough for CI.
T_DYNAMIC = 0.05
#: libcosim's steps on paper-fig8b-dynamic [s], halving; each divides the built-in's 8e-5 s.
DYNAMIC_STEPS = (2e-5, 1e-5, 5e-6)
#: max |P - P_ref| / P0 and max |w0 - w0_ref| / max|w0_ref| allowed at the finest step
#: (measured 0.03; explicit coupling is first order, see docs/interop.md).
DYNAMIC_TOLERANCE = 0.05
#: Each halving of the step must shrink the difference at least this much (first order: 2).
MIN_RATIO = 1.6

#: paper-fig8b's first 8 ms (100 built-in steps); the explicit run chatters from the first steps.
T_QUASI_STATIC = 0.008
QUASI_STATIC_STEPS = (8e-5, 1e-5, 1e-6)


def _libcosim_run(scenario: Scenario, fmu_build, step: float, tend: float):
    fmus = fmu_build(scenario.n_masses)
    return run_track_vehicle(
        fmus.track,
        fmus.vehicle,
        track_parameters(scenario, InputMode.SAMPLE),
        vehicle_parameters(scenario, InputMode.SAMPLE),
        tend,
        step,
    )


def _differences(scenario: Scenario, series, reference) -> tuple[float, float]:
    """(max |dP| / P0, max |dw0| / max |w0_ref|) at the reference's communication points."""
    every = round(scenario.run.step / (series.t[1] - series.t[0]))
    P, w0 = series["P"][::every], series["w0"][::every]
    assert np.allclose(series.t[::every], reference.t, rtol=0, atol=1e-12)
    dP = float(np.max(np.abs(P - reference.P))) / scenario.P0
    dw = float(np.max(np.abs(w0 - reference.w0))) / float(np.max(np.abs(reference.w0)))
    return dP, dw


@pytest.fixture(scope="module")
def fig8b_dynamic() -> Scenario:
    return builtin("paper-fig8b-dynamic").replace(tend=T_DYNAMIC)


@pytest.fixture(scope="module")
def fig8b_dynamic_reference(fig8b_dynamic, fmu_dir):
    """wheelrail's iterating master on the FMUs at the built-in's step (8e-5 s)."""
    return run_scenario(fig8b_dynamic, backend="fmu", fmu_dir=fmu_dir).result


def test_track_model_dynamic_reaches_libcosim(fig8b_dynamic, fmu_build) -> None:
    """The String parameter track_model = "dynamic" set through libcosim is the one the
    Track FMU uses: its response to a force step is not the quasi-static alpha(0) P."""
    series = _libcosim_run(fig8b_dynamic, fmu_build, 8e-5, 8e-5 * 3)
    assert series.completed and series.all_finite()
    P1, w1 = series["P"][1], series["w0"][2]
    quasi_static = alpha0(fig8b_dynamic.track.params, fig8b_dynamic.track.v) * P1
    assert 0 < w1 < 0.1 * quasi_static


def test_fig8b_dynamic_converges_to_iterating_master(fig8b_dynamic, fig8b_dynamic_reference, fmu_build) -> None:
    """Weak loop: the explicit libcosim run approaches wheelrail's at first order in the step."""
    diffs = []
    for step in DYNAMIC_STEPS:
        series = _libcosim_run(fig8b_dynamic, fmu_build, step, T_DYNAMIC)
        assert series.completed
        assert series.all_finite(), f"non-finite values at step {step}"
        diffs.append(_differences(fig8b_dynamic, series, fig8b_dynamic_reference))
    report = ", ".join(f"h={h:g}: dP/P0={dP:.4f} dw0={dw:.4f}" for h, (dP, dw) in zip(DYNAMIC_STEPS, diffs))
    for (dP0, dw0), (dP1, dw1) in zip(diffs, diffs[1:]):
        assert dP0 / dP1 > MIN_RATIO and dw0 / dw1 > MIN_RATIO, report
    assert diffs[-1][0] < DYNAMIC_TOLERANCE and diffs[-1][1] < DYNAMIC_TOLERANCE, report


def test_libcosim_is_a_plain_jacobi_master(fig8b_dynamic, fmu_dir, open_fmu) -> None:
    """libcosim's fixed-step algorithm gives what a hand-written explicit Jacobi master over
    fmpy gives (outputs at t copied to the inputs, then both FMUs step to t + h)."""
    step, n = 8e-5, 100

    track = open_fmu(fmu_dir / "Track.fmu", values=track_parameters(fig8b_dynamic, InputMode.SAMPLE))
    vehicle = open_fmu(fmu_dir / "Vehicle.fmu", values=vehicle_parameters(fig8b_dynamic, InputMode.SAMPLE))
    track.init()
    vehicle.init()
    P, w0 = [vehicle.get(["P"])[0]], [track.get(["w0"])[0]]
    u = track.get(["u_rail"])[0]
    for k in range(n):
        track.set({"P": P[-1]})
        vehicle.set({"u_rail": u})
        track.step(k * step, step)
        vehicle.step(k * step, step)
        w, u = track.get(["w0", "u_rail"])
        P.append(vehicle.get(["P"])[0])
        w0.append(w)
    series = run_track_vehicle(
        fmu_dir / "Track.fmu",
        fmu_dir / "Vehicle.fmu",
        track_parameters(fig8b_dynamic, InputMode.SAMPLE),
        vehicle_parameters(fig8b_dynamic, InputMode.SAMPLE),
        n * step,
        step,
    )
    np.testing.assert_allclose(series["P"], P, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(series["w0"], w0, rtol=1e-12, atol=1e-18)


def test_loop_gain_of_the_quasi_static_hertz_case() -> None:
    """The number behind the divergence: linearised Hertz stiffness at the static load,
    k_H = dP/dxi = 1.5 C_H^(2/3) P0^(1/3), times the quasi-static compliance alpha(0; v)."""
    s = builtin("paper-fig8b")
    k_H = 1.5 * s.contact.C_H ** (2 / 3) * s.P0 ** (1 / 3)
    gain = k_H * alpha0(s.track.params, s.track.v)
    assert 60 < gain < 90  # 77 for Table 1 at v = 100 m/s


def test_explicit_master_diverges_on_quasi_static_hertz(fmu_build, fmu_dir) -> None:
    """paper-fig8b: loop gain ~77 > 1, so libcosim's explicit coupling amplifies any
    mismatch ~77-fold per step until the Hertz law clips it: the contact chatters between
    loss of contact and forces many times the true one, at every step size tried, while
    wheelrail's iterating master stays in contact with a smooth force."""
    scenario = builtin("paper-fig8b").replace(tend=T_QUASI_STATIC)
    reference = run_scenario(scenario, backend="fmu", fmu_dir=fmu_dir).result
    assert np.all(np.isfinite(reference.P)) and np.all(reference.P[0, 1:] > 0)
    P_ref = float(reference.P.max())  # 0.45 P0 at 8 ms
    for step in QUASI_STATIC_STEPS:
        series = _libcosim_run(scenario, fmu_build, step, T_QUASI_STATIC)
        assert series.completed  # libcosim reports success ...
        if not series.all_finite():
            continue  # ... diverged to non-finite values
        P = series["P"]
        lost = float(np.mean(P[1:] == 0.0))
        assert lost > 0.1, f"step {step}: contact lost at {lost:.0%} of the steps"  # ... or wildly wrong
        assert P.max() > 3 * P_ref, f"step {step}: max P = {P.max():.4g} N vs {P_ref:.4g} N"
