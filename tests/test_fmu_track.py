"""Track.fmu through fmpy's FMU2Slave against the track physics in process."""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from track_model.irregularity import Corrugation, ProfileIrregularity
from track_model.params import TrackParams
from track_model.receptance import alpha0

OUT = ["w0", "z", "u_rail"]
FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR = 1, 2, 3  # fmi2Status codes
P0 = 98.1e3  # N, the paper's static wheel load


@pytest.fixture
def track(fmu_dir, open_fmu):
    return lambda values=None, name=None: open_fmu(fmu_dir / "Track.fmu", name, values)


@pytest.mark.parametrize("mode", ["sample", "step-end"])
def test_constant_force_gives_alpha0_times_P_and_corrugation_under_wheel(track, mode):
    corr = Corrugation(e=0.35e-3, x_z1=0.5, x_z2=4.0, wavelength=1.0)
    inst = track({"input_mode": mode, "x_z1": corr.x_z1, "x_z2": corr.x_z2, "P": P0})
    inst.init()
    w0 = alpha0(TrackParams(), 100.0) * P0
    assert inst.get(OUT) == [w0, 0.0, w0]
    h, seen = 1e-3, []
    for k in range(50):
        t = k * h
        inst.step(t, h)
        z = corr(100.0 * (t + h))
        assert inst.get(OUT) == [w0, z, w0 + z]
        seen.append(z)
    assert min(seen) < -0.9 * corr.e  # the wheel crossed the corrugation


def test_parameters_are_used(track):
    values = {"E": 200e9, "I": 3.0e-5, "rho": 55.0, "K0": 5e6, "c": 2e3, "G_P": 30e6, "H_P": 0.2, "v": 60.0}
    inst = track({**values, "P": 5e4})
    inst.init()
    assert inst.get(list(values)) == list(values.values())
    params = TrackParams(**{k: v for k, v in values.items() if k != "v"})
    assert inst.get(["w0"]) == [alpha0(params, 60.0) * 5e4]


def test_sample_mode_outputs_follow_the_input_just_set(track):
    inst = track()
    inst.init()
    a = alpha0(TrackParams(), 100.0)
    for P in (1e4, 7e4, -2e3):
        inst.set({"P": P})
        assert inst.get(["w0", "u_rail"]) == [a * P, a * P]
    inst.step(0.0, 1e-4)
    inst.set({"P": 3e4})
    assert inst.get(["w0"]) == [a * 3e4]


def test_step_end_mode_outputs_change_only_in_do_step(track):
    inst = track({"input_mode": "step-end", "P": 1e4})
    inst.init()
    a = alpha0(TrackParams(), 100.0)
    inst.set({"P": 5e4})
    assert inst.get(["w0"]) == [a * 1e4]
    inst.step(0.0, 1e-4)
    assert inst.get(["w0"]) == [a * 5e4]


def test_outputs_in_initialisation_mode(track):
    inst = track({"P": 2e4})
    assert inst.get(["w0"]) == [alpha0(TrackParams(), 100.0) * 2e4]


def test_profile_file_replaces_the_corrugation(track, tmp_path):
    csv = tmp_path / "profile.csv"
    csv.write_text("x,z\n0.0,0.0\n0.5,-1e-4\n1.0,2e-4\n")
    inst = track({"profile_file": str(csv), "x_z1": 0.0, "v": 10.0})
    assert inst.get_string("profile_file") == str(csv)
    inst.init()
    profile = ProfileIrregularity((0.0, 0.5, 1.0), (0.0, -1e-4, 2e-4))
    h = 0.01
    for k in range(12):
        inst.step(k * h, h)
        assert inst.get(["z"]) == [profile(10.0 * (k * h + h))]


def test_state_round_trip_is_bit_identical(track):
    inst = track({"x_z1": 0.0, "P": P0})
    inst.init()
    h, forces = 1e-3, [P0 * (1 + 0.1 * math.sin(k)) for k in range(20)]

    def run(k0):
        out = []
        for k in range(k0, k0 + 10):
            inst.step(k * h, h)
            inst.set({"P": forces[k]})
            out.append(inst.get(OUT + ["P"]))
        return out

    run(0)
    state = inst.fmu.getFMUstate()
    at_save = inst.get(OUT + ["P"])
    first = run(10)
    inst.fmu.setFMUstate(state)
    assert inst.get(OUT + ["P"]) == at_save  # the input is part of the state
    assert run(10) == first
    inst.fmu.setFMUstate(state)  # a state can be restored more than once
    assert run(10) == first
    inst.fmu.freeFMUstate(state)


def test_two_instances_side_by_side(track):
    a = track({"x_z1": 0.0, "P": P0}, name="trackA")
    b = track({"x_z1": 0.0, "v": 50.0, "e": 1e-3, "P": 2 * P0}, name="trackB")
    a.init()
    b.init()
    alpha_a, alpha_b = alpha0(TrackParams(), 100.0), alpha0(TrackParams(), 50.0)
    corr_a, corr_b = Corrugation(x_z1=0.0), Corrugation(e=1e-3, x_z1=0.0)
    h = 1e-3
    for k in range(20):
        a.step(k * h, h)
        b.step(k * h, h)
        t = k * h + h
        assert a.get(["w0", "z"]) == [alpha_a * P0, corr_a(100.0 * t)]
        assert b.get(["w0", "z"]) == [alpha_b * 2 * P0, corr_b(50.0 * t)]


@pytest.mark.parametrize(
    "values, name",
    [
        ({"E": 0.0}, "E"),
        ({"E": -1.0}, "E"),
        ({"rho": 0.0}, "rho"),
        ({"rho": -60.0}, "rho"),
        ({"I": float("nan")}, "I"),
        ({"K0": float("nan")}, "K0"),
        ({"v": 1e4}, "v"),
        ({"wavelength": 0.0}, "wavelength"),
        ({"profile_file": "/nonexistent/profile.csv"}, "profile_file"),
        ({"input_mode": "held"}, "input_mode"),
        ({"track_model": "exact"}, "track_model"),
        ({"initial": "moving"}, "initial"),
    ],
)
def test_bad_parameter_is_reported_and_steps_refused(track, values, name):
    inst = track(values)
    with pytest.raises(FMICallException) as err:
        inst.init()  # fmi2Error from fmi2ExitInitializationMode, the reason logged
    assert err.value.status == FMI2_ERROR
    assert any(f"`{name}`" in m and "invalid parameter" in m for m in inst.errors()), inst.messages
    with pytest.raises(FMICallException) as err:
        inst.step(0.0, 1e-4)
    assert err.value.status == FMI2_ERROR  # FMI's error state: no stepping
    assert math.isnan(inst.get(["w0"])[0])


def test_v_at_critical_velocity_is_refused(track):
    inst = track({"v": TrackParams().v_cr})
    with pytest.raises(FMICallException) as err:
        inst.init()
    assert err.value.status == FMI2_ERROR
    assert any("`v`" in m and "v_cr" in m for m in inst.errors())


def test_nan_input_is_refused_then_recoverable(track):
    inst = track()
    inst.init()
    inst.set({"P": float("nan")})
    with pytest.raises(FMICallException) as err:
        inst.step(0.0, 1e-4)
    assert err.value.status == FMI2_DISCARD  # not taken, the FMU still at t: retry with a finite P
    assert any("`P`" in m for _, _, m in inst.messages)
    inst.set({"P": P0})
    inst.step(0.0, 1e-4)
    assert inst.get(["w0"]) == [alpha0(TrackParams(), 100.0) * P0]


def test_parameter_set_after_initialisation_is_ignored_with_a_warning(track):
    inst = track()
    inst.init()
    inst.set({"E": 1.0})
    assert inst.get(["E"]) == [TrackParams().E]
    assert any(s == FMI2_WARNING and "`E`" in m for s, _, m in inst.messages)


def test_setting_an_output_is_refused_not_fatal(track):
    inst = track({"P": P0})
    inst.init()
    state = inst.fmu.getFMUstate()
    with pytest.raises(FMICallException) as err:
        inst.set({"w0": 1.0})
    assert err.value.status == FMI2_ERROR  # an error, not fmi2Fatal, and the host goes on
    assert any("`w0`" in m for m in inst.errors())
    assert inst.get(["w0"]) == [alpha0(TrackParams(), 100.0) * P0]  # the output is unchanged
    inst.fmu.setFMUstate(state)  # FMI 2.0: a stored state takes the instance out of the error state
    inst.step(0.0, 1e-4)
    assert inst.get(["w0"]) == [alpha0(TrackParams(), 100.0) * P0]


@pytest.mark.parametrize("initial", ["rest", "static"])
def test_dynamic_track_matches_in_process(track, initial):
    from wheelrail.cosim.component import InputMode
    from track_model.track import TrackSetup
    from wheelrail.cosim.direct import track_component as make_track_component
    from track_model.realisation import dynamic_response

    inst = track({"track_model": "dynamic", "initial": initial, "P": P0})
    inst.init()
    params = TrackParams()
    setup = TrackSetup(params, 100.0, Corrugation(), dynamic_response(params, 100.0, preload=initial == "static"))
    comp = make_track_component(setup, InputMode.SAMPLE)
    comp.set_input(P0)
    comp.start()
    h = 1e-4
    for k in range(100):
        P = P0 * (1.0 + 0.2 * math.sin(0.3 * k))
        inst.step(k * h, h)
        comp.do_step(k * h, h)
        inst.set({"P": P})
        comp.set_input(P)
        assert inst.get(OUT) == [comp.outputs()[n] for n in OUT]
