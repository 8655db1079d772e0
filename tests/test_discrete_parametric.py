"""Parametric instability on the discrete track (Vesnitskii & Metrikine 1993; Verichev & Metrikine
2003): a heavy mass on a periodically varying stiffness grows near 2 f0 = v/d, and the model must
not hide it by numerical damping.  An exaggerated track for a fast test: Euler–Bernoulli rail,
d = 1.2 m, stiff pads and ballast (the stiffness varies by 37 % over a bay), no damping; a
2000 kg mass on a 1.5e9 N/m linear contact under 100 kN, f0 ~ 41 Hz, 1 s."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from track_model.discrete.modal import ring_modes
from track_model.discrete.moving import DiscreteMovingResponse
from track_model.discrete.params import DiscreteTrackParams

threadpoolctl = pytest.importorskip("threadpoolctl")

MASS, K_C, F = 2000.0, 1.5e9, 1e5  # kg, N/m, N
TRACK = DiscreteTrackParams(d=1.2, k_p=5e8, k_b=2e8, beta_r=0.0, c_p=0.0, c_b=0.0, rail="euler-bernoulli")


@pytest.fixture(scope="module")
def setup():
    with threadpoolctl.threadpool_limits(1):
        modes = ring_modes(TRACK, 30, 8, 5e3)
    s = np.linspace(0.0, TRACK.d, 17, endpoint=False)

    def mass_on_track(f: float) -> float:  # 1 - omega^2 m (alpha_mean + 1/k_c): the mass's resonance
        return 1.0 - (2.0 * math.pi * f) ** 2 * MASS * (modes.receptance([f], s).real.mean() + 1.0 / K_C)

    return modes, brentq(mass_on_track, 5.0, 60.0)


def _growth(modes, v: float, h: float, T: float = 1.0) -> float:
    """Peak-to-peak of the mass's displacement over the last fifth of T over the first fifth;
    trapezoidal mass, linear contact solved at each step end (w affine in P_end)."""
    resp = DiscreteMovingResponse(modes, v, 0.0)
    r = resp.initial(F)
    u, vel, P = resp.deflection(r, F) + F / K_C, 0.0, F
    n = round(T / h)
    us = np.empty(n)
    for k in range(n):
        w0 = resp.deflection(resp.advance(r, P, 0.0, h), 0.0)
        cw = resp.step_compliance(r, h)[0, 0]
        u0, cu = u + h * vel + h * h / (4.0 * MASS) * (2.0 * F - P), -h * h / (4.0 * MASS)
        P1 = K_C * (u0 - w0) / (1.0 + K_C * (cw - cu))
        vel1 = vel + h / (2.0 * MASS) * (2.0 * F - P - P1)
        u, vel = u + 0.5 * h * (vel + vel1), vel1
        r, P = resp.advance(r, P, P1, h), P1
        us[k] = u
    q = n // 5
    return float(np.ptp(us[-q:]) / np.ptp(us[:q]))


def test_mass_grows_at_twice_its_frequency_and_not_by_the_step(setup):
    modes, f0 = setup
    v = 2.0 * f0 * TRACK.d  # v/d = 2 f0: the first zone
    coarse, fine = _growth(modes, v, 1e-4), _growth(modes, v, 5e-5)
    assert coarse > 100.0, coarse  # measured 616
    assert abs(fine / coarse - 1.0) < 0.01, (coarse, fine)  # the growth is the physics', not the step's


def test_mass_stays_bounded_outside_the_zone(setup):
    modes, f0 = setup
    assert _growth(modes, 0.8 * 2.0 * f0 * TRACK.d, 1e-4) < 1.5  # measured 1.00
