"""The discrete track's convergence: the continuous limit (d -> 0), the ring length, the modal truncation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from track_model.discrete.frequency import static_compliance
from track_model.discrete.modal import ring_modes
from track_model.discrete.params import DiscreteTrackParams

threadpoolctl = pytest.importorskip("threadpoolctl")

K0 = 5.0e7  # N/m^2: the Winkler modulus the supports smear into (about ballasted-uic60's)
RIGID_PAD = 1e15  # N/m: 1e8 x the stiffest support below; stiffer only adds rounding (~1e-7 at d = 0.05 m)


def test_continuous_limit_is_the_winkler_beam_as_d4():
    """Rigid pads, m_s -> 0, k_b = K0 d: k^-1(s) -> beta/(2 K0), beta = (K0/(4 EI))^(1/4), as O(d^4)
    (Euler–Bernoulli rail: the Winkler beam's deflection under a point load)."""
    EI = DiscreteTrackParams().EI
    w_winkler = (K0 / (4.0 * EI)) ** 0.25 / (2.0 * K0)
    errors = []
    for d in (0.8, 0.4, 0.2, 0.1):
        p = DiscreteTrackParams(rail="euler-bernoulli", d=d, k_p=RIGID_PAD, m_s=1e-3, k_b=K0 * d,
                                c_p=0.0, c_b=0.0, beta_r=0.0)
        errors.append(np.abs(static_compliance(p, [0.0, d / 2], n_bays=int(60 / d), n_el=2) / w_winkler - 1.0))
    errors = np.array(errors)
    order = np.log2(errors[:-1] / errors[1:])  # measured: 4.35, 4.14, 4.05 (s = 0); 4.28, 4.09, 4.02 (d/2)
    assert np.all((order > 3.8) & (order < 4.5)), order
    assert np.all(errors[-1] < 3e-6), errors[-1]


F = np.r_[np.geomspace(10.0, 3000.0, 200), np.linspace(1030.0, 1130.0, 200)]  # with pinned–pinned


def _alpha(n_bays: int, n_el: int, f_cut: float) -> np.ndarray:
    with threadpoolctl.threadpool_limits(1):
        return ring_modes(DiscreteTrackParams(), n_bays, n_el, f_cut).receptance(F, [0.0, 0.3])


def test_ring_length():
    """The ring's error is the wave that comes round once; the slowest decay is near pinned–pinned
    (rail damping only): 60 m is not enough, 120 m (the default) is, against 240 m."""
    a400 = _alpha(400, 12, math.inf)
    e200 = np.max(np.abs(_alpha(200, 12, math.inf) / a400 - 1.0))  # measured 4.7e-5
    e100 = np.max(np.abs(_alpha(100, 12, math.inf) / a400 - 1.0))  # measured 0.9 %
    assert e200 < 1e-4 < 1e-3 < e100, (e100, e200)


def test_modal_truncation_with_residual_flexibility():
    """The modes up to f_cut plus the static part of the rest against all modes; exact at f = 0."""
    full = _alpha(100, 24, math.inf)
    errors = [np.max(np.abs(_alpha(100, 24, f_cut) / full - 1.0)) for f_cut in (15e3, 30e3, 60e3)]
    assert errors[0] > errors[1] > errors[2], errors  # measured 2.0 %, 1.0 %, 1.4e-5 (the default: 60 kHz)
    assert errors[2] < 1e-4, errors
    modes = ring_modes(DiscreteTrackParams(), 100, 24, 8e3)
    s = np.array([0.0, 0.0123, 0.3, 0.5555])
    static = modes.receptance([0.0], s)[0]
    assert np.max(np.abs(static / static_compliance(DiscreteTrackParams(), s, 100, 24) - 1.0)) < 1e-9
