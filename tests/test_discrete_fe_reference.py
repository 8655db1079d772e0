"""The discrete track's moving wheel against an independent long finite-element track
(tests/reference/discrete_fe_newmark.py: fixed frame, Newmark, absorbing ends): a 600 kg wheel
under 100 kN, Hertz C_H = 98.92e9 N/m^1.5, smooth rail, 50 m/s, from static equilibrium above a
sleeper and at mid-span; the transient's first 20 ms.  Two such wheels 2.5 m apart, coupled
through the rail, in both; and the reference's several wheels: far apart, each is one wheel alone."""
from __future__ import annotations

import numpy as np
import pytest

from tests.reference.discrete_fe_newmark import FETrack, FEWheelTrack
from tests.test_discrete_moving import C_H, M_WHEEL, P0, UIC60, _wheel_run
from track_model.discrete.modal import ring_modes
from track_model.discrete.moving import DiscreteMovingResponse

threadpoolctl = pytest.importorskip("threadpoolctl")

V = 50.0
T = 0.02  # s
H_MODEL = 2e-5  # s: the model's step (the notes' bound for pinned-pinned and the Hertz resonance)
H_REF = 1e-5  # s: Newmark's error at 2e-5 s is 7e-4 P0 here, 4x less at 1e-5 s (measured)


@pytest.fixture(scope="module")
def runs():
    p = UIC60
    t = FETrack(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.k_p, p.c_p, p.m_s,
                p.k_b, p.c_b, n_bays=100, n_el=12, absorb=15.0)
    fe = FEWheelTrack(t, H_REF)
    with threadpoolctl.threadpool_limits(1):
        modes = ring_modes(p, 100, 12, 60e3)  # the same element size as the reference
    out = {}
    for s0 in (0.0, 0.3):
        ref = fe.run(50 * p.d + s0, V, M_WHEEL, P0, C_H, round(T / H_REF))[1::2]  # at the model's steps
        model = _wheel_run(DiscreteMovingResponse(modes, V, s0), H_MODEL, round(T / H_MODEL))
        out[s0] = (model, ref)
    return out


@pytest.mark.parametrize("s0", [0.0, 0.3], ids=["above-sleeper", "mid-span"])
def test_transient_against_the_finite_element_track(runs, s0):
    """The whole curve (so the extremes and their times too; the times of extremes alone are
    ill-posed here: two maxima within 0.01 % of each other, 0.36 ms apart, above a sleeper)."""
    model, ref = runs[s0]
    assert np.max(np.abs(model - ref)) < 5e-4 * P0  # measured 1.8e-4 P0 (above a sleeper)
    for pick in (np.max, np.min):
        assert abs(pick(model) - pick(ref)) < 2e-3 * P0


def _two_wheel_run(resp: DiscreteMovingResponse, h: float, n: int) -> np.ndarray:
    """_wheel_run for independent wheels (each M_WHEEL under P0, Hertz): the contact forces at each
    step end by Newton on all of them, w affine in them through the step compliance (n_w, n_w)."""
    nw = resp.n_contacts
    loads = np.full(nw, P0)
    r = resp.initial(loads)
    u, vel, P = resp.deflections(r, loads) + (P0 / C_H) ** (2.0 / 3.0), np.zeros(nw), loads.copy()
    cu, eye = -h * h / (4.0 * M_WHEEL), np.eye(nw)
    out = np.empty((nw, n))
    for k in range(n):
        w0 = resp.deflections(resp.advance(r, P, np.zeros(nw), h), np.zeros(nw))
        cw = resp.step_compliance(r, h)
        u0 = u + h * vel + h * h / (4.0 * M_WHEEL) * (2.0 * P0 - P)
        P1 = P.copy()
        for _ in range(50):
            xi = u0 + cu * P1 - w0 - cw @ P1
            jac = 1.5 * C_H * np.sqrt(np.maximum(xi, 0.0))[:, None] * (cu * eye - cw) - eye
            step = np.linalg.solve(jac, C_H * np.maximum(xi, 0.0) ** 1.5 - P1)
            P1 -= step
            if np.max(np.abs(step)) < 1e-9 * P0:
                break
        vel1 = vel + h / (2.0 * M_WHEEL) * (2.0 * P0 - P - P1)
        u, vel = u + 0.5 * h * (vel + vel1), vel1
        r = resp.advance(r, P, P1, h)
        P = P1
        out[:, k] = P
    return out


@pytest.fixture(scope="module")
def fe_light():
    p = UIC60
    return FEWheelTrack(FETrack(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.k_p, p.c_p,
                                p.m_s, p.k_b, p.c_b, n_bays=100, n_el=12, absorb=15.0), H_REF)


def test_two_wheels_against_the_finite_element_track(fe_light):
    """Wheels 2.5 m apart (the second 0.1 m past a sleeper): the cross terms through the rail in
    the model's ring and in the reference's beam, the first 20 ms, as the one wheel above."""
    p = UIC60
    with threadpoolctl.threadpool_limits(1):
        modes = ring_modes(p, 100, 12, 60e3)
    model = _two_wheel_run(DiscreteMovingResponse(modes, V, 0.0, (0.0, 2.5)), H_MODEL, round(T / H_MODEL))
    x1 = 50 * p.d
    ref = fe_light.run_wheels([x1, x1 - 2.5], V, M_WHEEL, P0, C_H, round(T / H_REF))[:, 1::2]
    alone = fe_light.run(x1 - 2.5, V, M_WHEEL, P0, C_H, round(T / H_REF))[1::2]
    assert np.max(np.abs(model - ref)) < 5e-4 * P0  # measured 2.8e-4, 3.4e-4 P0 (Newmark at 1e-5 s: ~2e-4)
    # the coupling is seen: the second wheel differs from itself alone by 1.8e-2 P0
    assert np.max(np.abs(ref[1] - alone)) > 10.0 * np.max(np.abs(model[1] - ref[1]))


def test_reference_wheels_far_apart_are_each_one_wheel(fe_light):
    """24.4 m apart on the reference's 60 m beam, 10 ms: each wheel's P is that of the wheel alone
    (the track's static reach is a few metres; the waves of the start that cross 24 m are small)."""
    p, n = UIC60, round(0.01 / H_REF)
    xs = (68 * p.d + 0.1, 27 * p.d + 0.3)
    both = fe_light.run_wheels(xs, V, M_WHEEL, P0, C_H, n)
    for i, x in enumerate(xs):
        assert np.max(np.abs(both[i] - fe_light.run(x, V, M_WHEEL, P0, C_H, n))) < 1e-6 * P0  # measured 2e-9 P0
