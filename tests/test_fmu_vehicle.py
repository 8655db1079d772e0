"""Vehicle.fmu through fmpy's FMU2Slave against the in-process vehicle component."""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from wheelrail.cosim.component import InputMode
from wheelrail.model.fmu_variables import OUTPUT, vehicle_variables
from track_model.irregularity import Corrugation
from track_model.params import TrackParams
from track_model.receptance import alpha0
from vehicle_model.vehicle import VehicleSetup
from wheelrail.cosim.direct import vehicle_component as make_vehicle_component
from vehicle_model.linear import chain_vehicle
from vehicle_model.params import ChainParams, ContactParams, InitialState

H = 1e-4  # s
STEPS = 400
FMI2_DISCARD, FMI2_ERROR = 2, 3  # fmi2Status


def rail(t: float) -> float:
    """A prescribed rail displacement [m]: a slow dip plus a fast ripple that makes the
    Hertz contact open."""
    return 0.6e-3 * (1.0 - math.cos(2 * math.pi * 15.0 * t)) + 2e-4 * math.sin(2 * math.pi * 210.0 * t)


def outputs(n: int) -> list[str]:
    return ["P"] + [f"w[{i}]" for i in range(1, n + 1)]


def in_process(n: int, values: dict):
    """The component the FMU wraps, built from the physics API (defaults: the FMU's)."""
    p = {v.name: v.default for v in vehicle_variables(n) if v.causality != OUTPUT} | values
    chain = ChainParams(
        m=tuple(p[f"m[{i}]"] for i in range(1, n + 1)),
        k=tuple(p[f"k[{i}]"] for i in range(1, n)),
        c=tuple(p[f"c[{i}]"] for i in range(1, n)),
        g=p["g"],
        gravity=p["gravity"],
    )
    contact = ContactParams(law=p["contact"], C_H=p["C_H"], k_c=p["k_c"])
    setup = VehicleSetup(chain_vehicle(chain), contact, InitialState(p["initial"]))
    return make_vehicle_component(setup, InputMode(p.get("input_mode", "sample")))


def drive_fmu(inst, n: int, mode: str, steps: int = STEPS, k0: int = 0) -> list[list[float]]:
    out = []
    for k in range(k0, k0 + steps):
        if mode == "step-end":
            inst.set({"u_rail": rail((k + 1) * H)})
            inst.step(k * H, H)
        else:
            inst.step(k * H, H)
            inst.set({"u_rail": rail((k + 1) * H)})
        out.append(inst.get(outputs(n)))
    return out


def drive_component(comp, n: int, mode: str, steps: int = STEPS) -> list[list[float]]:
    names, out = outputs(n), []
    for k in range(steps):
        if mode == "step-end":
            comp.set_input(rail((k + 1) * H))
            comp.do_step(k * H, H)
        else:
            comp.do_step(k * H, H)
            comp.set_input(rail((k + 1) * H))
        o = comp.outputs()
        out.append([o[name] for name in names])
    return out


@pytest.fixture
def vehicle(fmu_build, open_fmu):
    def open_(n: int = 3, values: dict | None = None, name: str | None = None):
        inst = open_fmu(fmu_build(n).vehicle, name, values)
        return inst

    return open_


@pytest.mark.parametrize("mode", ["sample", "step-end"])
@pytest.mark.parametrize("contact", ["permanent", "linear", "hertz"])
@pytest.mark.parametrize("n", [1, 3, 4])
def test_matches_in_process_component_bit_for_bit(vehicle, n, contact, mode):
    values = {"contact": contact, "input_mode": mode, "u_rail": rail(0.0)}
    inst = vehicle(n, values)
    inst.init()
    got = drive_fmu(inst, n, mode)
    comp = in_process(n, values)
    comp.set_input(rail(0.0))
    comp.start()
    want = drive_component(comp, n, mode)
    assert got == want
    if contact == "hertz":
        forces = [row[0] for row in got]
        assert min(forces) == 0.0 < max(forces)  # the contact opened and closed


@pytest.mark.parametrize("mode", ["sample", "step-end"])
def test_static_start_and_physical_weights(vehicle, mode):
    values = {"initial": "static", "gravity": "each", "input_mode": mode, "m[2]": 2500.0, "k[2]": 4e5, "c[1]": 0.0}
    inst = vehicle(3, values)
    inst.init()
    comp = in_process(3, values)
    comp.start()
    assert drive_fmu(inst, 3, mode, 100) == drive_component(comp, 3, mode, 100)


def test_defaults_are_table_1(vehicle):
    inst = vehicle(3)
    chain, contact = ChainParams(), ContactParams()
    names = ["m[1]", "m[2]", "m[3]", "k[1]", "k[2]", "c[1]", "c[2]", "g", "C_H", "k_c"]
    assert inst.get(names) == [*chain.m, *chain.k, *chain.c, chain.g, contact.C_H, contact.k_c]
    assert [inst.get_string(s) for s in ("contact", "gravity", "initial", "input_mode")] == [
        "hertz", "wheel", "rest", "sample"]


@pytest.mark.parametrize("n", [1, 4])
def test_variables_for_n_masses(fmu_build, n):
    from fmpy import read_model_description

    names = {v.name for v in read_model_description(str(fmu_build(n).vehicle)).modelVariables}
    assert {f"m[{i}]" for i in range(1, n + 1)} | {f"w[{i}]" for i in range(1, n + 1)} <= names
    assert {f"k[{i}]" for i in range(1, n)} | {f"c[{i}]" for i in range(1, n)} <= names
    assert f"m[{n + 1}]" not in names and f"k[{n}]" not in names and f"w[{n + 1}]" not in names


def test_sample_mode_outputs_follow_the_input_just_set(vehicle):
    inst = vehicle(3, {"contact": "permanent"})
    inst.init()
    for u in (0.0, 1e-3, -2e-4):
        inst.set({"u_rail": u})
        assert inst.get(["w[1]"]) == [u]  # the wheel rides on the rail
    inst.step(0.0, H)
    p1 = inst.get(["P"])
    inst.set({"u_rail": 1e-4})
    assert inst.get(["P"]) != p1


@pytest.mark.parametrize("mode", ["sample", "step-end"])
def test_state_round_trip_is_bit_identical(vehicle, mode):
    inst = vehicle(3, {"input_mode": mode})
    inst.init()
    drive_fmu(inst, 3, mode, 150)
    state = inst.fmu.getFMUstate()
    first = drive_fmu(inst, 3, mode, 150, k0=150)
    inst.fmu.setFMUstate(state)
    assert drive_fmu(inst, 3, mode, 150, k0=150) == first
    # serialised, and restored into a fresh instance
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    other = vehicle(3, {"input_mode": mode}, name=f"restored-{mode}")
    other.init()
    copy = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(copy)
    assert drive_fmu(other, 3, mode, 150, k0=150) == first
    other.fmu.freeFMUstate(copy)


def test_state_restores_into_an_instance_with_other_parameters(vehicle):
    inst = vehicle(3, {"contact": "linear", "m[3]": 5000.0})
    inst.init()
    drive_fmu(inst, 3, "sample", 50)
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    first = drive_fmu(inst, 3, "sample", 50, k0=50)
    other = vehicle(3, name="defaults")
    other.init()
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert other.get_string("contact") == "linear" and other.get(["m[3]"]) == [5000.0]
    assert drive_fmu(other, 3, "sample", 50, k0=50) == first


def test_instances_side_by_side_do_not_interfere(vehicle, fmu_dir, open_fmu):
    """Two Vehicle FMUs (N = 3 Hertz, N = 4 linear), two instances of one, and a Track, stepped
    interleaved in one process, each match their own in-process reference."""
    cases = [(3, {"contact": "hertz"}), (4, {"contact": "linear"}), (3, {"contact": "permanent"})]
    insts = [vehicle(n, dict(v), name=f"veh{i}") for i, (n, v) in enumerate(cases)]
    track = open_fmu(fmu_dir / "Track.fmu", "track", {"x_z1": 0.0, "P": 1e5})
    comps = [in_process(n, v) for n, v in cases]
    for inst in insts + [track]:
        inst.init()
    for comp in comps:
        comp.start()
    corr, w0 = Corrugation(x_z1=0.0), alpha0(TrackParams(), 100.0) * 1e5
    for k in range(200):
        for inst, comp, (n, _) in zip(insts, comps, cases):
            inst.step(k * H, H)
            comp.do_step(k * H, H)
            u = rail((k + 1) * H)
            inst.set({"u_rail": u})
            comp.set_input(u)
        track.step(k * H, H)
        for inst, comp, (n, _) in zip(insts, comps, cases):
            o = comp.outputs()
            assert inst.get(outputs(n)) == [o[name] for name in outputs(n)]
        assert track.get(["w0", "z"]) == [w0, corr(100.0 * (k * H + H))]


@pytest.mark.parametrize(
    "values, name",
    [
        ({"m[1]": 0.0}, "m[1]"),
        ({"m[2]": -2000.0}, "m[2]"),
        ({"m[3]": float("nan")}, "m[3]"),
        ({"k[1]": 0.0}, "k[1]"),
        ({"k[2]": -1.0}, "k[2]"),
        ({"c[1]": -1.0}, "c[1]"),
        ({"C_H": float("nan")}, "C_H"),
        ({"k_c": 0.0}, "k_c"),
        ({"g": 0.0}, "g"),
        ({"contact": "elastic"}, "contact"),
        ({"gravity": "none"}, "gravity"),
        ({"initial": "moving"}, "initial"),
        ({"input_mode": "held"}, "input_mode"),
    ],
)
def test_bad_parameter_is_reported_and_steps_refused(vehicle, values, name):
    inst = vehicle(3, values)
    with pytest.raises(FMICallException) as err:
        inst.init()  # fmi2Error from fmi2ExitInitializationMode, the reason logged
    assert err.value.status == FMI2_ERROR
    assert any(f"`{name}`" in m and "invalid parameter" in m for m in inst.errors()), inst.messages
    with pytest.raises(FMICallException) as err:
        inst.step(0.0, H)
    assert err.value.status == FMI2_ERROR  # FMI's error state: no stepping
    assert math.isnan(inst.get(["P"])[0])
    inst.free()
    fresh = vehicle(3)  # the host and the FMU are still usable
    fresh.init()
    fresh.step(0.0, H)


def test_reset_starts_over(vehicle):
    inst = vehicle(3, {"contact": "linear"})
    inst.init()
    first = drive_fmu(inst, 3, "sample", 30)
    inst.fmu.reset()
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set({"contact": "linear"})
    inst.init()
    assert drive_fmu(inst, 3, "sample", 30) == first
