"""cosim_component.SampledComponent semantics with the real track and vehicle components.

SAMPLE (standard FMI): the input set at a communication point is the value there, and the
outputs at that point follow it (feedthrough); do_step accepts the pending step.
STEP_END: start() fixes the start state; the input set before do_step(t, h) is the value at
t + h.  Both must give the same discrete trajectory, bit for bit, when driven with the same
input sequence, and a restored snapshot must continue bit-identically, any number of times.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest

from wheelrail.cosim.component import InputMode, SampledComponent
from track_model.track import TrackSetup
from wheelrail.cosim.direct import track_component as make_track_component
from track_model.irregularity import Corrugation
from track_model.params import TrackParams
from track_model.receptance import alpha0
from vehicle_model.vehicle import VehicleSetup
from wheelrail.cosim.direct import vehicle_component as make_vehicle_component
from vehicle_model.linear import chain_vehicle
from vehicle_model.newmark import NewmarkStepper, initial_state
from vehicle_model.params import ChainParams, ContactParams, InitialState

H = 1e-4  # s
V = 100.0  # m/s
CORR = Corrugation(e=0.35e-3, x_z1=0.5, x_z2=2.0)  # under the wheel for 5 ms <= t <= 20 ms


def rail(t: float) -> float:
    """A prescribed rail input [m]: a slow sag plus a 300 Hz ripple (Hertz stays closed
    from the static start, opens from rest in the first steps: both code paths)."""
    return 2e-4 * (1.0 - math.cos(2 * math.pi * 15.0 * t)) + 2e-5 * math.sin(2 * math.pi * 300.0 * t)


def force(t: float) -> float:
    """A prescribed contact force [N] for the track."""
    return 98.1e3 * (1.0 + 0.3 * math.sin(2 * math.pi * 40.0 * t))


def track(mode: InputMode) -> SampledComponent:
    return make_track_component(TrackSetup(TrackParams(), V, CORR), mode)


def vehicle(mode: InputMode, law: str = "hertz", gravity: str = "wheel", initial: str = "rest") -> SampledComponent:
    veh = chain_vehicle(ChainParams(gravity=gravity))
    return make_vehicle_component(VehicleSetup(veh, ContactParams(law=law), InitialState(initial)), mode)


VEHICLES = [
    ("hertz", "wheel", "rest"),
    ("hertz", "each", "static"),
    ("linear", "wheel", "static"),
    ("permanent", "each", "rest"),
]
Maker = Callable[[InputMode], SampledComponent]
MAKERS: dict[str, tuple[Maker, Callable[[float], float]]] = {
    "track": (track, force),
    **{f"vehicle-{law}-{g}-{i}": ((lambda m, a=(law, g, i): vehicle(m, *a)), rail) for law, g, i in VEHICLES},
}


def drive(comp: SampledComponent, u: Callable[[float], float], k0: int, k1: int) -> list[dict[str, float]]:
    """Communication points t_k = k H for k0 < k <= k1 (the component sits at t_{k0}, its
    input at t_{k0} already set), with the protocol of the component's mode:
    SAMPLE: do_step(t_k) then set u(t_{k+1});  STEP_END: set u(t_{k+1}) then do_step(t_k)."""
    out = []
    for k in range(k0, k1):
        if comp.input_mode is InputMode.SAMPLE:
            comp.do_step(k * H, H)
            comp.set_input(u((k + 1) * H))
        else:
            comp.set_input(u((k + 1) * H))
            comp.do_step(k * H, H)
        out.append(dict(comp.outputs()))
    return out


def begin(comp: SampledComponent, u: Callable[[float], float]) -> dict[str, float]:
    comp.set_input(u(0.0))
    comp.start()
    return dict(comp.outputs())


# ------------------------------------------------------------------ SAMPLE semantics
def test_sample_mode_vehicle_outputs_follow_input_at_current_point() -> None:
    """Feedthrough: after do_step to t1, each input value set at t1 gives the outputs of the
    step [t0, t1] ending with it, computed independently with a fresh stepper."""
    comp = vehicle(InputMode.SAMPLE)
    veh = chain_vehicle(ChainParams())
    ct = ContactParams()
    st0 = initial_state(veh, ct, InitialState.REST, 0.0)
    comp.set_input(0.0)
    assert comp.outputs()["P"] == st0.P and comp.outputs()["w[1]"] == 0.0
    comp.do_step(0.0, H)
    seen = {}
    for u in (0.0, -2e-6, 3e-6, -2e-6):
        comp.set_input(u)
        out = dict(comp.outputs())
        expected = NewmarkStepper(veh, ct).advance(st0, u, H, H)
        assert out["P"] == expected.P
        assert [out[f"w[{i}]"] for i in (1, 2, 3)] == expected.x.tolist()
        assert seen.setdefault(u, out) == out  # the same input gives the same outputs again
    assert seen[0.0]["P"] != seen[3e-6]["P"]  # the outputs really depend on the input
    # do_step accepts the pending step with the latest input (-2e-6)
    comp.do_step(H, H)
    state = comp.get_state()["accepted"]
    assert state.u == -2e-6 and state.P == seen[-2e-6]["P"]


def test_sample_mode_start_state_follows_input_until_first_step() -> None:
    """In SAMPLE mode the start state is not fixed until the first do_step (start() is a
    no-op), so a master can still solve the loop at t = 0."""
    comp = vehicle(InputMode.SAMPLE, law="linear")
    comp.set_input(0.0)
    comp.start()
    assert not comp.started
    comp.set_input(-1e-6)
    assert comp.outputs()["P"] == pytest.approx(1.5e9 * 1e-6, rel=1e-14)  # compression -u0
    comp.do_step(0.0, H)
    assert comp.started and comp.get_state()["accepted"].P == pytest.approx(1.5e3, rel=1e-14)


def test_sample_mode_track_feedthrough_is_quasi_static() -> None:
    comp = track(InputMode.SAMPLE)
    a0 = alpha0(TrackParams(), V)
    comp.set_input(1.0e5)
    assert comp.outputs()["w0"] == a0 * 1.0e5
    comp.do_step(0.0, H)
    for P in (5e4, 1.2e5, 0.0):
        comp.set_input(P)
        assert comp.outputs()["w0"] == a0 * P


# ------------------------------------------------------------------ STEP_END semantics
def test_step_end_mode_vehicle_uses_step_end_input() -> None:
    comp = vehicle(InputMode.STEP_END)
    veh = chain_vehicle(ChainParams())
    ct = ContactParams()
    comp.set_input(-1e-6)  # before start(): outputs follow the input (start value)
    assert comp.outputs()["P"] == pytest.approx(98.92e9 * 1e-9, rel=1e-14)
    comp.set_input(0.0)
    assert comp.outputs()["P"] == 0.0
    with pytest.raises(RuntimeError, match="start"):
        comp.do_step(0.0, H)
    comp.start()
    assert comp.started
    before = dict(comp.outputs())
    comp.set_input(-3e-6)  # the value at t = H: no effect until the step is taken
    assert comp.outputs() == before
    comp.do_step(0.0, H)
    st0 = initial_state(veh, ct, InitialState.REST, 0.0)
    expected = NewmarkStepper(veh, ct).advance(st0, -3e-6, H, H)
    out = comp.outputs()
    assert out["P"] == expected.P and [out[f"w[{i}]"] for i in (1, 2, 3)] == expected.x.tolist()
    comp.set_input(5e-6)
    assert comp.outputs()["P"] == expected.P


# ------------------------------------------------------------------ both modes agree
STEPS = 300  # 30 ms: the wheel crosses the whole corrugation (x from 0.5 m to 2 m)


@pytest.mark.parametrize("name", list(MAKERS))
def test_sample_and_step_end_give_identical_trajectories(name: str) -> None:
    make, u = MAKERS[name]
    runs = {}
    for mode in InputMode:
        comp = make(mode)
        runs[mode] = [begin(comp, u)] + drive(comp, u, 0, STEPS)
    assert runs[InputMode.SAMPLE] == runs[InputMode.STEP_END]  # bit-identical floats
    values = np.array([list(o.values()) for o in runs[InputMode.SAMPLE]])
    assert np.all(np.isfinite(values)) and np.ptp(values[:, 0]) > 0.0


@pytest.mark.parametrize("law, gravity, initial", VEHICLES)
def test_vehicle_component_trajectory_equals_direct_newmark_loop(law: str, gravity: str, initial: str) -> None:
    """The component adds no arithmetic of its own: same floats as a plain stepper loop."""
    veh = chain_vehicle(ChainParams(gravity=gravity))
    ct = ContactParams(law=law)
    st = initial_state(veh, ct, InitialState(initial), rail(0.0))
    stepper = NewmarkStepper(veh, ct)
    direct = []
    for k in range(STEPS):
        st = stepper.advance(st, rail((k + 1) * H), k * H + H, H)
        direct.append([st.P, *st.x.tolist()])
    comp = vehicle(InputMode.SAMPLE, law, gravity, initial)
    begin(comp, rail)
    via = [list(o.values()) for o in drive(comp, rail, 0, STEPS)]
    assert via == direct


@pytest.mark.parametrize("mode", list(InputMode))
def test_quasi_static_track_returns_alpha0_P_and_u_rail(mode: InputMode) -> None:
    """w0 = alpha(0; v) P (Eq. 5), z = z(v t) of the corrugation under the wheel, u_rail =
    w0 + z.  The component's time is t_k + H (as the master passes it), within an ulp of
    (k+1) H."""
    comp = track(mode)
    a0 = alpha0(TrackParams(), V)
    outs = [begin(comp, force)] + drive(comp, force, 0, STEPS)
    for k, out in enumerate(outs):
        t = (k - 1) * H + H if k else 0.0
        assert out["w0"] == a0 * force(k * H)
        assert out["z"] == CORR(V * t)
        assert out["z"] == pytest.approx(CORR(V * k * H), rel=1e-9, abs=1e-12 * CORR.e)
        assert out["u_rail"] == out["w0"] + out["z"]
    z = np.array([o["z"] for o in outs])
    assert z.min() == pytest.approx(-CORR.e, rel=1e-6) and np.count_nonzero(z) > 100


# ------------------------------------------------------------------ state save / restore
@pytest.mark.parametrize("after_set_input", [True, False])
@pytest.mark.parametrize("mode", list(InputMode))
@pytest.mark.parametrize("name", list(MAKERS))
def test_restore_gives_bit_identical_continuations(name: str, mode: InputMode, after_set_input: bool) -> None:
    """Snapshot at t_k (after the input there is set, or right after do_step), continue,
    restore, continue again, restore again: three identical continuations, each equal to
    the uninterrupted run."""
    make, u = MAKERS[name]
    k = 120
    reference = make(mode)
    begin(reference, u)
    uninterrupted = drive(reference, u, 0, 2 * k)

    comp = make(mode)
    begin(comp, u)
    drive(comp, u, 0, k - 1)
    if after_set_input:
        drive(comp, u, k - 1, k)  # at t_k with u(t_k) set (SAMPLE: a pending step exists)
        snapshot = comp.get_state()
        first = drive(comp, u, k, 2 * k)
    else:  # between do_step and setting the input (SAMPLE) / after set_input (STEP_END)
        if mode is InputMode.SAMPLE:
            comp.do_step((k - 1) * H, H)
            snapshot = comp.get_state()
            comp.set_input(u(k * H))
        else:
            comp.set_input(u(k * H))
            snapshot = comp.get_state()
            comp.do_step((k - 1) * H, H)
        first = [dict(comp.outputs())] + drive(comp, u, k, 2 * k)
    continuations = [first]
    for _ in range(2):
        comp.set_state(snapshot)
        if not after_set_input:
            if mode is InputMode.SAMPLE:
                comp.set_input(u(k * H))
            else:
                comp.do_step((k - 1) * H, H)
            continuations.append([dict(comp.outputs())] + drive(comp, u, k, 2 * k))
        else:
            continuations.append(drive(comp, u, k, 2 * k))
    assert continuations[0] == continuations[1] == continuations[2]
    assert continuations[0][-k:] == uninterrupted[k:]


def test_snapshot_is_independent_of_later_steps() -> None:
    """Taking a snapshot, stepping on and taking another leaves the first one unchanged."""
    comp = vehicle(InputMode.STEP_END)
    begin(comp, rail)
    drive(comp, rail, 0, 10)
    snap = comp.get_state()
    X_before = snap["accepted"].X.copy()
    drive(comp, rail, 10, 50)
    comp.get_state()
    assert np.array_equal(snap["accepted"].X, X_before) and snap["input"] == rail(10 * H)


def test_two_vehicle_components_do_not_interfere() -> None:
    """Interleaving two components with different inputs gives each its solo trajectory
    (each has its own stepper and prediction cache)."""
    def other(t: float) -> float:
        return -rail(t) * 0.5

    solo_a, solo_b = vehicle(InputMode.SAMPLE), vehicle(InputMode.SAMPLE)
    begin(solo_a, rail)
    begin(solo_b, other)
    ref_a, ref_b = drive(solo_a, rail, 0, 100), drive(solo_b, other, 0, 100)
    a, b = vehicle(InputMode.SAMPLE), vehicle(InputMode.SAMPLE)
    begin(a, rail)
    begin(b, other)
    out_a, out_b = [], []
    for k in range(100):
        out_a += drive(a, rail, k, k + 1)
        out_b += drive(b, other, k, k + 1)
    assert out_a == ref_a and out_b == ref_b
