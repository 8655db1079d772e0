"""The discrete track's moving wheel against an independent long finite-element track
(tests/reference/discrete_fe_newmark.py: fixed frame, Newmark, absorbing ends): a 600 kg wheel
under 100 kN, Hertz C_H = 98.92e9 N/m^1.5, smooth rail, 50 m/s, from static equilibrium above a
sleeper and at mid-span; the transient's first 20 ms."""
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
