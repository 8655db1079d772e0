"""The moving-load Green's function h(t): EWM (frequency domain) vs modal superposition
(time domain), its integral alpha(0; v) and its sqrt(t) start.

Tolerance of EWM vs modal, 2e-6 of max|h|: the EWM's residual spectrum after the two-term
asymptote decays like Omega^{-7/2}, so its truncation at the Nyquist frequency of dt = 1e-4 s
costs ~1e-8 (Table 1) to ~4e-7 (0.9 v_cr, where the v^2 term of the asymptote is large);
wrap-around is damped by e^{-16}; the modal quadrature is converged to ~1e-7 (checked
against a run with twice the panels and truncation wavenumber while writing it).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import zeta

from track_model.green import (
    alpha_array,
    green_function_ewm,
    green_function_modal,
    small_time_asymptote,
    step_response_ewm,
)
from track_model.params import TrackParams
from track_model.receptance import alpha0, alpha_residues

TABLE1 = TrackParams()
FIG5 = TrackParams(G_P=0.0)  # the paper's Fig. 5 track (K1 = 0)

CASES = [
    pytest.param(TABLE1, 100.0, id="table1-100"),
    pytest.param(FIG5, 100.0, id="GP0-100"),
    pytest.param(TABLE1, 0.9 * TABLE1.v_cr, id="table1-0.9vcr"),
    pytest.param(TrackParams(c=0.0), 100.0, id="undamped-100"),
]


def _sample_indices(n: int) -> np.ndarray:
    """A few samples near t = 0 and a sparse spread over the window (modal cost ~ t)."""
    return np.unique(np.r_[1:6, np.linspace(6, n - 1, 26).astype(int)])


def test_alpha_array_matches_alpha_residues():
    rng = np.random.default_rng(1)
    for params, v in ((TABLE1, 100.0), (FIG5, 100.0), (TABLE1, 0.0), (TABLE1, 0.9 * TABLE1.v_cr)):
        Om = np.concatenate((rng.uniform(-3e3, 3e3, 12), [0.0, 1e5]))
        Om = np.concatenate((Om, Om - 1j * rng.uniform(1.0, 50.0, Om.size)))
        got = alpha_array(params, v, Om)
        want = np.array([alpha_residues(params, v, w) for w in Om])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=0)


@pytest.mark.parametrize("params, v", CASES)
def test_ewm_matches_modal(params, v):
    t, h = green_function_ewm(params, v, 0.6, 6001)
    idx = _sample_indices(t.size)
    hm = green_function_modal(params, v, t[idx])
    assert np.abs(hm - h[idx]).max() <= 2e-6 * np.abs(h).max()


def test_window_parameter_is_a_numerical_device():
    """eta only moves the integration line: h must not depend on it (damped track)."""
    _, h8 = green_function_ewm(TABLE1, 100.0, 0.6, 6001)
    for eta_T in (4.0, 12.0):
        _, h = green_function_ewm(TABLE1, 100.0, 0.6, 6001, eta_T=eta_T)
        assert np.abs(h - h8).max() <= 1e-6 * np.abs(h8).max()


@pytest.mark.parametrize(
    "params, v", [(TABLE1, 100.0), (FIG5, 100.0), (TABLE1, 0.0), (TABLE1, 0.9 * TABLE1.v_cr)]
)
def test_integral_of_h_is_alpha0(params, v):
    """int_0^inf h dt = alpha(0; v) (Eq. 5–6).  Trapezoid on the EWM samples with Navot's
    correction for the sqrt(t) start: T - I = zeta(-1/2) B dt^1.5 + zeta(-3/2) B (2/3) c2 dt^2.5;
    h(1.5 s) ~ 1e-10 max|h| (foundation damping e^{-13 t})."""
    t, h = green_function_ewm(params, v, 1.5, 15001)
    dt = t[1]
    a = small_time_asymptote(params, v)
    trap = dt * (h.sum() - 0.5 * h[-1])
    integral = trap - zeta(-0.5) * a.B * dt**1.5 - zeta(-1.5) * a.B * (2 / 3) * a.c2 * dt**2.5
    assert integral == pytest.approx(alpha0(params, v), rel=1e-6)


def test_step_response_tends_to_alpha0():
    t, s = step_response_ewm(FIG5, 100.0, 1.5, 15001)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(alpha0(FIG5, 100.0), rel=1e-7)


@pytest.mark.parametrize("params, v", [(TABLE1, 100.0), (FIG5, 100.0)])
def test_small_time_sqrt_law(params, v):
    """h ~ B sqrt(t) (1 + (2/3) c2 t): Euler–Bernoulli beam, B = 1/(sqrt(2 pi) rho^3/4 EI^1/4),
    checked on the modal evaluation (which does not use the asymptote)."""
    a = small_time_asymptote(params, v)
    t = np.geomspace(1e-5, 1e-4, 3)
    ratio = green_function_modal(params, v, t) / (a.B * np.sqrt(t))
    assert np.abs(ratio - 1.0).max() < 0.02
    # the remainder after the first correction is O(t^2): remainder / t^2 ~ constant
    second = (ratio - 1.0 - (2.0 / 3.0) * a.c2 * t) / t**2
    assert np.ptp(second) <= 0.1 * np.abs(second).max()
    # log-log slope -> 1/2
    slope = np.diff(np.log(green_function_modal(params, v, [1e-7, 2e-7]))) / math.log(2.0)
    assert slope[0] == pytest.approx(0.5, abs=1e-4)


def test_h_vanishes_at_zero_and_before():
    _, h = green_function_ewm(TABLE1, 100.0, 0.1, 1001)
    assert abs(h[0]) <= 1e-6 * np.abs(h).max()  # FFT residual at t = 0
    assert np.all(green_function_modal(TABLE1, 100.0, [-1.0, 0.0]) == 0.0)


def test_speed_enters_as_the_moving_point_and_c2():
    """v changes h beyond the leading sqrt(t) term only (B is speed independent), and the
    c2 coefficient matches the large-Omega expansion of alpha numerically."""
    for v in (0.0, 300.0):
        a = small_time_asymptote(TABLE1, v)
        Om = 1e7
        ratio = alpha_array(TABLE1, v, Om) / (a.A * (1j * Om) ** -1.5)
        assert ((ratio - 1.0) * 1j * Om).real == pytest.approx(a.c2, rel=1e-5)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"t_max": 0.0, "n": 10}, "t_max"), ({"t_max": 1.0, "n": 2}, "n"),
     ({"t_max": 1.0, "n": 10, "eta_T": -1.0}, "eta_T")],
)
def test_ewm_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        green_function_ewm(TABLE1, 100.0, **kwargs)
