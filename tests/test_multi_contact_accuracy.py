"""The several-contact dynamic built-ins against the long finite beam of
tests/reference/finite_beam_multi.py (issue 21, point 4), and their outputs (timeseries.csv,
summary.json, the rail gauge).  In a file of their own: the finite beam's runs are the longest
part of the several-contact tests.

Tolerances: the coupling converges every step to rtol = 1e-10; the difference to the finite beam
is the package's step error (second order) plus the reference's own, both stated below.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

import wheelrail
from wheelrail.io.results import write_run

from reference.finite_beam_multi import MovingVehicle, corrugation, reference_run, richardson

P0 = 98100.0  # N: (1125 + 2000 + 6875) kg x 9.81, the paper's static wheel load


#: The several-contact dynamic built-ins and the accuracy they are held to (issue 21): 1e-3 P0 in
#: P_i and 1e-3 in w0_i/w_static at their default settings (step 3.2e-5 s).
SEVERAL_DYNAMIC = ("two-wheel-fig8c-dynamic", "bogie-fig8c-dynamic", "car-fig8c-dynamic")
#: The car's check is `slow` (python -m pytest -m slow): its cold offset fits and its four-contact
#: reference take minutes on a shared 2-core machine; its numbers are in docs/accuracy.md.
CAR = "car-fig8c-dynamic"
ACCURACY = 1e-3


def _moving_vehicle(s) -> MovingVehicle:
    """The scenario's vehicle (its matrices, wheels and trailing distances) for the finite beam."""
    veh = s.vehicle.linear
    return MovingVehicle(veh.M, veh.C, veh.K, veh.G, tuple(veh.wheels), tuple(s.trailing))


@functools.cache
def _against_finite_beam(name: str):
    """The built-in at its default settings (direct backend) and the long finite beam with the same
    vehicle: Richardson of 2.5e-5 and 1.25e-5 s (its own error 2.0e-4 in P/P0 and 2.5e-6 in
    w0/w_static on the two-wheel case, tests/reference/finite_beam_multi.py), from rest, Hertz."""
    s = wheelrail.builtin(name)
    run = wheelrail.run_scenario(s, backend="direct")
    coarse, fine = (reference_run(s.track.params, s.track.v, _moving_vehicle(s), s.run.tend, dt, contact="hertz",
                                  C_H=s.contact.C_H, irregularity=corrugation(), initial="rest")[0]
                    for dt in (2.5e-5, 1.25e-5))
    return run, richardson(coarse, fine)


@pytest.fixture(scope="module")
def dynamic_two_wheel():
    return _against_finite_beam("two-wheel-fig8c-dynamic")


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if name == CAR else name
                                  for name in SEVERAL_DYNAMIC])
def test_several_dynamic_contacts_within_1e_3_of_the_long_finite_beam(name: str) -> None:
    """Within 1e-3 P0 in P_i and 1e-3 in w0_i/w_static (issue 21, point 4).  The package's error is
    the step's, second order, led by the 789 Hz rail mode trapped between neighbouring wheels.
    Measured (python bench/accuracy_several.py) against this test's reference: two-wheel and bogie
    3.5e-3 at 8e-5 s, 8.7e-4 at 4e-5 s, 5.5e-4 at 3.2e-5 s (the default), 3.4e-4 at 2.5e-5 s; the car
    3.9e-3 at 8e-5 s, 7.2e-4 at 3.2e-5 s; w0_i/w_static 1.1e-5 at 3.2e-5 s.  Against Richardson of
    1.25e-5 and 6.25e-6 s (error ~4e-5; --reference 1.25e-5 6.25e-6) the car gives 6.8e-4 at
    3.2e-5 s and 4.1e-4 at 2.5e-5 s."""
    run, ref = _against_finite_beam(name)
    r, s = run.result, run.scenario
    assert s.run.step == 3.2e-5
    for i in range(r.P.shape[0]):
        dP = np.max(np.abs(np.interp(r.t, ref.t, ref.P[i]) - r.P[i])) / s.P0
        dw = np.max(np.abs(np.interp(r.t, ref.t, ref.w0[i]) - r.w0[i])) / s.w_static
        assert dP <= ACCURACY and dw <= ACCURACY, (i, dP, dw)
    assert r.P.max() > 1.3 * s.P0


def test_outputs_of_several_wheels(dynamic_two_wheel, tmp_path: Path) -> None:
    """timeseries.csv: P_i, w0_i, z_i, w0_i_bar, the DOFs by name, the gauge; summary.json per
    wheel.  The gauge at x_obs = 30 m, computed after the run in the fixed frame, reads the rail
    under wheel i as it passes (t = (30 + a_i)/v): the track's moving-frame output, an
    independent realisation (agreement 1e-3 w_static: the moving frame's truncation, the fixed
    frame's ring and linear interpolation between samples)."""
    run, _ = dynamic_two_wheel
    r, s = run.result, run.scenario
    summ = write_run(tmp_path, s, r, plot=False)
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    spec = s.vehicle.spec
    assert header == ["t", "P_1", "P_2", "w0_1", "w0_2", "z_1", "z_2", "w0_1_bar", "w0_2_bar",
                      *spec.dofs, "w_obs_1", "M_obs_1", "iterations", "flagged"]
    data = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", skiprows=1)
    assert data[:, header.index("P_2")] == pytest.approx(r.P[1], rel=1e-15)
    # wheel 2 sees the corrugation a_2/v later
    z2 = data[:, header.index("z_2")]
    assert np.flatnonzero(z2)[0] * s.run.step == pytest.approx((20.0 + 2.5) / s.track.v, abs=2 * s.run.step)
    w_obs = data[:, header.index("w_obs_1")]
    for i, a in enumerate(s.trailing):
        t_pass = (30.0 + a) / s.track.v
        assert np.interp(t_pass, r.t, w_obs) == pytest.approx(np.interp(t_pass, r.t, r.w0[i]),
                                                              abs=1e-3 * s.w_static)
    wheels = summ["wheels"]
    assert [w["wheel"] for w in wheels] == [1, 2] and [w["trailing_m"] for w in wheels] == [0.0, 2.5]
    assert wheels[1]["P_max_over_P0"] == pytest.approx(r.P[1].max() / P0)
    assert summ["gauges"][0]["x_obs"] == 30.0
    assert summ["gauges"][0]["w_bar_max"] > 1.0  # the two wheels' bowls add up under the gauge
