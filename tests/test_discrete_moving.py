"""Moving loads on the discrete track (track_model.discrete.moving): the static start, second order
in the step with a prescribed force and with a Hertzian wheel, the mean contact force, the cost."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.reference.periodic_tmm import PeriodicBeam, point_receptance, transfer_receptance, transfer_state
from track_model.discrete.modal import ring_modes
from track_model.discrete.moving import DiscreteMovingResponse
from track_model.discrete.params import DiscreteTrackParams

threadpoolctl = pytest.importorskip("threadpoolctl")

P0 = 100e3  # N: the wheel load
C_H = 98.92e9  # N/m^1.5: the Hertz constant
M_WHEEL = 600.0  # kg
UIC60 = DiscreteTrackParams()


@pytest.fixture(scope="module")
def modes():
    """A light ring for speed: 60 m, 12 elements per bay, modes to 60 kHz."""
    with threadpoolctl.threadpool_limits(1):
        return ring_modes(UIC60, 100, 12, 60e3)


def test_static_start_against_the_transfer_matrix(modes):
    """initial() is the static equilibrium: self and cross deflections of two loaded contacts
    2.5 m apart against the transfer-matrix method (pad in series with ballast)."""
    p = UIC60
    beam = PeriodicBeam(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.support_impedance)
    for x0 in (0.0, 0.3, 0.4567, -1.0):
        resp = DiscreteMovingResponse(modes, 50.0, x0, (0.0, 2.5))
        loads = np.array([P0, 0.6 * P0])
        w = resp.deflections(resp.initial(loads), loads)
        s1, s2 = x0 % p.d, (x0 - 2.5) % p.d
        cross = transfer_receptance(beam, 0.0, s2, 2.5).real  # load at contact 2, seen at contact 1
        own = [point_receptance(beam, 0.0, si)[0].real for si in (s1, s2)]
        ref = np.array([own[0] * loads[0] + cross * loads[1], own[1] * loads[1] + cross * loads[0]])
        assert np.max(np.abs(w / ref - 1.0)) < 1e-4, (x0, w, ref)


def _prescribed(modes, h: float, T: float) -> float:
    """w under a load moving at 50 m/s with P(t) = P0 (1 + 0.2 sin(2 pi 150 t)), at t = T."""
    resp = DiscreteMovingResponse(modes, 50.0, 0.1)
    force = lambda t: P0 * (1.0 + 0.2 * math.sin(2.0 * math.pi * 150.0 * t))  # noqa: E731
    r = resp.initial(force(0.0))
    n = round(T / h)
    for k in range(n):
        r = resp.advance(r, force(k * h), force((k + 1) * h), h)
    return resp.deflection(r, force(n * h))


def test_second_order_prescribed_force(modes):
    T = 0.004
    ref = _prescribed(modes, 2.5e-6, T)
    errors = [abs(_prescribed(modes, h, T) - ref) for h in (4e-5, 2e-5, 1e-5)]
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((order > 1.8) & (order < 2.3)), (errors, order)


def _wheel_run(resp: DiscreteMovingResponse, h: float, n: int) -> np.ndarray:
    """A one-DOF wheel (mass M_WHEEL, applied force P0 down; u, w positive down) on Hertz contact,
    trapezoidal rule for the wheel, the contact force at each step end by Newton on
    P = C_H max(u - w, 0)^1.5 with u and w affine in it; from static equilibrium."""
    w_static = resp.deflection(resp.initial(P0), P0)
    u, vel, P = w_static + (P0 / C_H) ** (2.0 / 3.0), 0.0, P0
    r = resp.initial(P0)
    out = np.empty(n)
    for k in range(n):
        w0 = resp.deflection(resp.advance(r, P, 0.0, h), 0.0)  # w at the step end for P_end = 0
        cw = resp.step_compliance(r, h)[0, 0]  # dw/dP_end
        # wheel: vel1 = vel + h/(2m)(2 P0 - P - P1), u1 = u + h/2 (vel + vel1)
        u0 = u + h * vel + h * h / (4.0 * M_WHEEL) * (2.0 * P0 - P)
        cu = -h * h / (4.0 * M_WHEEL)
        P1 = P
        for _ in range(50):
            xi = u0 + cu * P1 - w0 - cw * P1
            g = C_H * max(xi, 0.0) ** 1.5 - P1
            dg = 1.5 * C_H * math.sqrt(max(xi, 0.0)) * (cu - cw) - 1.0
            step = g / dg
            P1 -= step
            if abs(step) < 1e-9 * P0:
                break
        vel1 = vel + h / (2.0 * M_WHEEL) * (2.0 * P0 - P - P1)
        u, vel = u + 0.5 * h * (vel + vel1), vel1
        r = resp.advance(r, P, P1, h)
        P = P1
        out[k] = P
    return out


def test_second_order_hertzian_wheel(modes):
    """P's largest error at t = 1, 2, 3, 4 ms against h = 1.25e-6 s (measured: 2.7, 0.53, 0.13 N)."""
    resp = DiscreteMovingResponse(modes, 50.0, 0.0)
    h_ref, T = 1.25e-6, 0.004
    ref = _wheel_run(resp, h_ref, round(T / h_ref))[round(1e-3 / h_ref) - 1::round(1e-3 / h_ref)]
    errors = []
    for h in (4e-5, 2e-5, 1e-5):
        every = round(1e-3 / h)
        errors.append(np.max(np.abs(_wheel_run(resp, h, round(T / h))[every - 1::every] - ref)))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((order > 1.8) & (order < 2.5)), (errors, order)


def test_mean_contact_force_over_bays(modes):
    """In the sleeper-passing steady state the wheel's mean acceleration is zero, so P's mean over
    whole bays is the applied force; P varies over a bay by a few per cent."""
    v, h = 50.0, 2e-5
    resp = DiscreteMovingResponse(modes, v, 0.0)
    P = _wheel_run(resp, h, 10000)  # 0.2 s, 16.7 bays
    per_bay = round(UIC60.d / (v * h))  # 600 steps
    last = P[-6 * per_bay:]  # the last six bays
    assert abs(last.mean() / P0 - 1.0) < 1e-4, last.mean()
    spread = (last.max() - last.min()) / P0
    assert 0.005 < spread < 0.2, spread


def test_cost_per_step_independent_of_run_length(modes):
    """O(1) per step: the state keeps its size however long the run (the load's position and the
    K modal amplitudes, no history), and the response itself gains nothing as it steps (its
    arrays' bytes are the same after 1000 and 2000 steps).  Tests assert no wall times; the cost
    per step at two run lengths is measured by bench/bench_discrete_steady.py."""
    resp = DiscreteMovingResponse(modes, 50.0, 0.0)

    def held() -> int:
        return sum(a.nbytes for a in vars(resp).values() if isinstance(a, np.ndarray))

    before = held()
    sizes = []
    for n in (1000, 2000):
        r = resp.initial(P0)
        for _ in range(n):
            r = resp.advance(r, P0, P0, 2e-5)
        sizes.append(r.size)
    assert sizes == [resp.n_states, resp.n_states]
    assert held() == before


def test_no_numerical_damping_on_an_undamped_track():
    """With beta_r = c_p = c_b = 0 the modes are undamped (Re lambda = 0) and a free step keeps
    every modal amplitude: nothing would hide a parametric instability (Mathieu zones near
    2 f0/n = v/d are narrow and grow slowly; the scheme must not close them)."""
    with threadpoolctl.threadpool_limits(1):
        modes = ring_modes(DiscreteTrackParams(beta_r=0.0, c_p=0.0, c_b=0.0), 40, 6, 8e3)
    assert np.max(np.abs(modes.lam.real) / np.abs(modes.lam)) < 1e-9
    resp = DiscreteMovingResponse(modes, 0.0, 0.3)
    r = resp.initial(P0)
    y0 = np.abs(r.view(np.complex128)[1:])
    for _ in range(200):
        r = resp.advance(r, 0.0, 0.0, 2e-5)  # released: free vibration
    assert np.max(np.abs(np.abs(r.view(np.complex128)[1:]) - y0) / y0) < 1e-10


def _static_reference(x_load: float, x_obs: np.ndarray) -> np.ndarray:
    """(w, theta, M, Q) at x_obs >= x_load under P0 at x_load, by the transfer-matrix method."""
    p = UIC60
    beam = PeriodicBeam(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.support_impedance)
    s = x_load % p.d
    return np.array([transfer_state(beam, 0.0, s, x - x_load) for x in x_obs]).real * P0


def test_gauges_static(modes):
    """Deflection, moment and pad force at fixed points under a static load at mid-span, against
    the transfer-matrix method (all the light ring's modes are kept: exact), and the pads
    together carry the load."""
    resp = DiscreteMovingResponse(modes, 50.0, 0.3)
    r = resp.initial(P0)
    x_obs = np.array([0.3, 0.35, 0.6, 1.0, 1.8, 2.95])
    w, moment, pad = resp.gauges(r, x_obs)
    ref = _static_reference(0.3, x_obs)
    assert np.max(np.abs(w / ref[:, 0] - 1.0)) < 1e-9
    assert np.max(np.abs(moment - ref[:, 2])) < 1e-9 * np.max(np.abs(ref[:, 2]))
    sleepers = np.round(x_obs[1:] / UIC60.d) * UIC60.d  # the nearest sleepers, all ahead of the load
    at_sleepers = _static_reference(0.3, sleepers)[:, 0]
    assert np.max(np.abs(pad[1:] / (UIC60.support_stiffness * at_sleepers) - 1.0)) < 1e-9
    all_pads = resp.gauges(r, np.arange(modes.n_bays) * UIC60.d)[2]
    assert abs(all_pads.sum() / P0 - 1.0) < 1e-9


def test_truncated_modes_between_contacts():
    """With modes left out, their residual is kept for each contact's own deflection only; the
    cross term 2.5 m away misses the left-out modes' static part (small)."""
    with threadpoolctl.threadpool_limits(1):
        truncated = ring_modes(UIC60, 100, 24, 30e3)
    resp = DiscreteMovingResponse(truncated, 50.0, 0.3, (0.0, 2.5))
    loads = np.array([P0, 0.0])
    w = resp.deflections(resp.initial(loads), loads)
    cross = _static_reference(0.3 - 2.5, np.array([0.3]))[0, 0]  # reciprocity: load at 2, seen at 1
    assert abs(w[1] / cross - 1.0) < 1e-3, w[1] / cross - 1.0  # measured 3.6e-5 (2342 of 4998 modes kept)
