"""Checks of the independent finite-beam reference for the paper's Fig. 5 case.

The reference (tests/reference/finite_beam.py) is a monolithic modal + oscillator solver; here
it is checked for convergence (modes, beam length, time step), for its moving steady state and
normalisation, for its free ringing against the frequency-domain moving-load theory, and for
the closed forms of alpha(0; v).  Tolerances are 10x tighter than the required 1e-3 where the
measured changes allow it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from track_model.params import TrackParams

from wheelrail.report.finite_beam import (
    FIG5_REFERENCE_MAX,
    FIG5_REFERENCE_VALUES,
    bending_group_velocity,
    critical_velocity,
    default_n_modes,
    fig5_normalised,
    fig5_reference,
    quasi_static_alpha0,
)

PARAMS = TrackParams(G_P=0.0)
M1 = 1125.0
K1 = 6.3e6
G = 9.81
V = 100.0
EI = PARAMS.E * PARAMS.I

#: Convergence tolerance on the normalised w0, w1 (max over the run); the brief asks for 1e-3.
CONV_TOL = 1e-4


def _max_change(coarse, fine) -> float:
    """Max |change| of (w0_bar, w1_bar) between two runs, ``fine`` on an integer-refined grid."""
    n_c = len(coarse[0]) - 1
    n_f = len(fine[0]) - 1
    assert n_f % n_c == 0
    f = n_f // n_c
    np.testing.assert_allclose(coarse[0], fine[0][::f], rtol=0, atol=1e-12)
    return max(
        float(np.max(np.abs(coarse[1] - fine[1][::f]))),
        float(np.max(np.abs(coarse[2] - fine[2][::f]))),
    )


@pytest.fixture(scope="module")
def base():
    """Default reference run (t, w0_bar, w1_bar)."""
    return fig5_normalised()


# ------------------------------------------------------------------------------------------
# alpha(0; v)
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("G_P", [0.0, 43.3e6])
@pytest.mark.parametrize("v", [0.0, 50.0, 100.0, 300.0])
def test_alpha0_undamped_closed_form(G_P: float, v: float) -> None:
    """c = 0: (1/2pi) int dk / (a k^4 + b k^2 + c0) = 1 / (2 sqrt(c0) sqrt(b + 2 sqrt(a c0)))."""
    p = TrackParams(G_P=G_P, c=0.0)
    K1 = p.G_P * p.H_P
    b = K1 - p.rho * v * v
    exact = 1.0 / (2.0 * math.sqrt(p.K0) * math.sqrt(b + 2.0 * math.sqrt(EI * p.K0)))
    assert quasi_static_alpha0(p, v) == pytest.approx(exact, rel=1e-10)


def test_alpha0_static_limit_and_damping() -> None:
    """v = 0: beta/(2 K0) whatever c; at 100 m/s the damping lowers alpha0 only slightly."""
    beta = (PARAMS.K0 / (4.0 * EI)) ** 0.25
    assert quasi_static_alpha0(PARAMS, 0.0) == pytest.approx(beta / (2.0 * PARAMS.K0), rel=1e-10)
    a_damped = quasi_static_alpha0(PARAMS, V)
    a_undamped = quasi_static_alpha0(TrackParams(G_P=0.0, c=0.0), V)
    assert a_damped < a_undamped
    assert a_damped == pytest.approx(a_undamped, rel=1e-3)
    assert a_damped == pytest.approx(7.974192e-8, rel=1e-6)


def test_alpha0_rejects_supercritical() -> None:
    v_cr = critical_velocity(PARAMS)
    assert v_cr == pytest.approx(412.96, abs=0.01)
    with pytest.raises(ValueError, match="v_cr"):
        quasi_static_alpha0(PARAMS, v_cr)
    with pytest.raises(ValueError):
        quasi_static_alpha0(PARAMS, -1.0)


def test_group_velocity_is_d_omega_dk() -> None:
    for p in (PARAMS, TrackParams()):
        k = np.array([0.3, 1.0, 1.26, 3.0])
        omega = lambda kk: np.sqrt((EI * kk**4 + p.G_P * p.H_P * kk**2 + p.K0) / p.rho)  # noqa: E731
        h = 1e-6
        fd = (omega(k + h) - omega(k - h)) / (2 * h)
        np.testing.assert_allclose(bending_group_velocity(p, k), fd, rtol=1e-7)
    # the slowest waves that could come back from an end of the default beam (d = 220 m)
    assert float(bending_group_velocity(PARAMS, 1.26)) == pytest.approx(2 * 220 / 0.6, rel=1e-2)


# ------------------------------------------------------------------------------------------
# Convergence
# ------------------------------------------------------------------------------------------
def test_converged_in_modes(base) -> None:
    assert default_n_modes(500.0) == 1000
    assert _max_change(base, fig5_normalised(n_modes=1500)) < CONV_TOL


@pytest.mark.parametrize("length", [250.0, 1000.0])
def test_converged_in_length(base, length: float) -> None:
    """Shorter (ends 95 m away) and longer beams: end reflections are invisible at 1e-4."""
    assert _max_change(base, fig5_normalised(length=length)) < CONV_TOL


def test_converged_in_time_step(base) -> None:
    assert _max_change(base, fig5_normalised(dt=5e-5)) < CONV_TOL


def test_trapezoid_is_second_order() -> None:
    """Without Richardson the scheme converges at order 2 (successive differences ratio ~4)."""
    runs = [fig5_normalised(dt=dt, richardson=False) for dt in (2e-4, 1e-4, 5e-5)]
    d1 = _max_change(runs[0], runs[1])
    d2 = _max_change(runs[1], runs[2])
    assert 3.5 < d1 / d2 < 4.5
    assert d2 < 1e-3


def test_static_correction_is_the_limit_of_more_modes() -> None:
    """Uncorrected truncation errors fall like k_max^-3 towards the corrected result."""
    kw = dict(dt=1e-4, richardson=False)
    corrected = fig5_normalised(n_modes=2000, **kw)
    e1 = _max_change(fig5_normalised(n_modes=1000, static_correction=False, **kw), corrected)
    e2 = _max_change(fig5_normalised(n_modes=2000, static_correction=False, **kw), corrected)
    assert 5.0 < e1 / e2 < 11.0
    assert _max_change(fig5_normalised(n_modes=1000, **kw), corrected) < 0.02 * e2


# ------------------------------------------------------------------------------------------
# Reference values, equilibrium of the oscillator
# ------------------------------------------------------------------------------------------
def test_reference_values(base) -> None:
    t, w0, w1 = base
    dt = t[1] - t[0]
    for tk, (r0, r1) in FIG5_REFERENCE_VALUES.items():
        j = int(round(tk / dt))
        assert t[j] == pytest.approx(tk, abs=1e-12)
        assert w0[j] == pytest.approx(r0, abs=5e-5)
        assert w1[j] == pytest.approx(r1, abs=5e-5)
    assert w0.max() == pytest.approx(FIG5_REFERENCE_MAX[0], abs=5e-5)
    assert w1.max() == pytest.approx(FIG5_REFERENCE_MAX[1], abs=5e-5)
    # undamped start from rest: swings between ~0 and ~2 about the moving steady state
    assert -0.01 < w0.min() < 0.0 and 1.9 < w0.max() < 2.1


def test_oscillator_equations_hold() -> None:
    """P = k1 (w1 - w0) and m1 w1'' = m1 g - P (second differences), zero initial state."""
    t, w0, w1, P = fig5_reference()
    dt = t[1] - t[0]
    assert t[-1] == pytest.approx(0.6, abs=1e-12)
    assert w0[0] == w1[0] == P[0] == 0.0
    np.testing.assert_allclose(P, K1 * (w1 - w0), rtol=0, atol=1e-9 * M1 * G)
    acc = (w1[2:] - 2 * w1[1:-1] + w1[:-2]) / dt**2
    np.testing.assert_allclose(acc, G - P[1:-1] / M1, rtol=0, atol=2e-3 * G)


def test_returns_copies() -> None:
    t, w0, w1, P = fig5_reference()
    w0[:] = 0.0
    assert np.max(fig5_reference()[1]) > 0.0


def test_rejects_bad_geometry() -> None:
    with pytest.raises(ValueError, match="inside the beam"):
        fig5_reference(length=50.0)
    with pytest.raises(ValueError, match="inside the beam"):
        fig5_reference(x_start=480.0)
    with pytest.raises(ValueError, match="n_modes"):
        fig5_reference(n_modes=0)


# ------------------------------------------------------------------------------------------
# Moving steady state and normalisation
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("v", [V, 0.0])
def test_damped_oscillator_settles_on_w_static(v: float) -> None:
    """With a critically damped suspension w0 -> m1 g alpha0(v), w1 - w0 -> m1 g / k1."""
    c1 = 2.0 * math.sqrt(K1 * M1)
    t, w0, w1 = fig5_normalised(v=v, c1=c1)
    late = t >= 0.5
    assert np.max(np.abs(w0[late] - 1.0)) < 1e-4
    alpha0 = quasi_static_alpha0(PARAMS, v)
    assert np.max(np.abs((w1 - w0)[late] - 1.0 / (K1 * alpha0))) < 1e-4
    if v == 0.0:  # the standing load: the classical Winkler-beam value P beta / (2 K0)
        beta = (PARAMS.K0 / (4.0 * EI)) ** 0.25
        _, w0_si, _, _ = fig5_reference(v=v, c1=c1)
        assert w0_si[-1] == pytest.approx(M1 * G * beta / (2.0 * PARAMS.K0), rel=1e-4)


def _alpha_moving(Omega: complex, v: float) -> complex:
    """alpha(Omega; v) [m/N] of a harmonic load e^{i Omega t} moving at v, by quadrature."""
    rho, c, K0 = PARAMS.rho, PARAMS.c, PARAMS.K0

    def inv_d(k: float) -> complex:
        D = EI * k**4 - rho * v * v * k * k + (2 * rho * Omega * v - 1j * c * v) * k
        return 1.0 / (D + K0 - rho * Omega * Omega + 1j * c * Omega)

    def part(fn):
        return integrate.quad(lambda k: fn(inv_d(k) + inv_d(-k)), 0.0, np.inf,
                              epsabs=0.0, epsrel=1e-11, limit=400)[0]

    return (part(np.real) + 1j * part(np.imag)) / (2.0 * math.pi)


def test_free_ringing_matches_moving_receptance_root() -> None:
    """Late-time ringing = pole of the moving-oscillator / infinite-rail characteristic equation.

    m1 Omega^2 (1/k1 + alpha(Omega; v)) = 1 with Im Omega > 0 (decay through the foundation
    damping).  The reference's w1_bar(t) on 0.3 <= t <= 1.2 s is fitted with
    c0 + e^{-sigma t} (A cos w t + B sin w t); w, sigma and c0 must match the root and the
    steady state 1 + 1/(k1 alpha0).
    """
    alpha0 = quasi_static_alpha0(PARAMS, V)
    om0 = math.sqrt(1.0 / (M1 * (1.0 / K1 + alpha0)))
    root = optimize.newton(lambda om: M1 * om * om * (1.0 / K1 + _alpha_moving(om, V)) - 1.0,
                           om0 + 0.01j, tol=1e-12)
    assert root.real == pytest.approx(60.5686, abs=1e-3)
    assert root.imag == pytest.approx(0.2155, abs=1e-3)

    t, _, w1 = fig5_normalised(t_end=1.2)
    sel = t >= 0.3
    ts, ys = t[sel], w1[sel]

    def resid(x):
        c0, A, B, om, sig = x
        return c0 + np.exp(-sig * ts) * (A * np.cos(om * ts) + B * np.sin(om * ts)) - ys

    c_ss = 1.0 + 1.0 / (K1 * alpha0)
    fit = optimize.least_squares(resid, [c_ss, 1.0, 1.0, root.real, root.imag], x_scale="jac")
    c0, A, B, om, sig = fit.x
    assert np.max(np.abs(fit.fun)) < 1e-3
    assert om == pytest.approx(root.real, rel=1e-5)
    assert sig == pytest.approx(root.imag, rel=2e-2)
    assert c0 == pytest.approx(c_ss, abs=1e-3)
    assert math.hypot(A, B) == pytest.approx(c_ss, rel=0.05)  # started from rest at w1 = 0
