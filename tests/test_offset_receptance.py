"""alpha(Omega; v, xi) at an offset from the load: residues vs quadrature, Hetényi's line, the
leading/trailing asymmetry and its direction (pinned by the time integral of the modal h(xi, s)).

References are independent of the residues: QUADPACK on the real k axis
(alpha_offset_quadrature), Hetényi's closed form (1946), the wavenumber-mode Green's function
(green_function_modal_offset, no alpha) and an exponential-window FFT of alpha (Kausel &
Roësset 1992) for the time-domain check of that Green's function.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson

from track_model.green import alpha_array, green_function_modal
from track_model.offset_receptance import (
    alpha_offset,
    alpha_offset_quadrature,
    deflection_line,
    dispersion_roots_array,
    green_function_modal_offset,
    moment_line,
    receptance_matrix,
)
from track_model.params import TrackParams
from track_model.receptance import alpha0, alpha_residues, foundation_wavenumber

TABLE1 = TrackParams()
WINKLER = TrackParams(G_P=0.0, c=0.0)  # Hetényi's beam on a Winkler foundation
OFFSETS = (1.0, -1.0, 2.5, -2.5, 5.0, -5.0)


def hetenyi(params: TrackParams, x):
    """Hetényi (1946): w(x)/P and M(x)/P of an infinite beam on a Winkler foundation."""
    b, ax = foundation_wavenumber(params), np.abs(x)
    e = np.exp(-b * ax)
    return (b / (2 * params.K0) * e * (np.cos(b * ax) + np.sin(b * ax)),
            e * (np.cos(b * ax) - np.sin(b * ax)) / (4 * b))


@pytest.mark.parametrize("v", [100.0, 0.9 * TABLE1.v_cr], ids=["100", "0.9vcr"])
@pytest.mark.parametrize("xi", OFFSETS)
def test_residues_match_quadrature_static(v, xi):
    # 1e-10: both are converged to ~1e-15 (measured); QUADPACK is asked for 1e-11
    res = complex(alpha_offset(TABLE1, v, xi))
    quad = alpha_offset_quadrature(TABLE1, v, xi)
    assert abs(res.imag) <= 1e-14 * abs(res.real)  # alpha(0) is real (odd imaginary integrand)
    assert abs(quad - res) <= 1e-10 * abs(res)


@pytest.mark.parametrize("Omega", [100.0, 255.0, 1000.0, 5000.0])
@pytest.mark.parametrize("xi", [2.5, -2.5, 18.0])
def test_residues_match_quadrature_harmonic(Omega, xi):
    # 255 rad/s is at the radiation threshold (sharpest alpha); 1e-9 relative to alpha(0; v):
    # the near-axis roots make QUADPACK's cycles harder, measured 2e-15
    res = complex(alpha_offset(TABLE1, 100.0, xi, Omega))
    quad = alpha_offset_quadrature(TABLE1, 100.0, xi, Omega)
    assert abs(quad - res) <= 1e-9 * alpha0(TABLE1, 100.0)


def test_zero_offset_is_the_contact_receptance_and_continuous():
    Om = np.array([0.0, 50.0, 255.0, 3e3, 1e5, 200.0 - 30j])
    for v in (0.0, 100.0, 0.9 * TABLE1.v_cr):
        got = alpha_offset(TABLE1, v, 0.0, Om)
        # the same roots and residues at xi = 0 (measured: exact, and 8.6e-15 against the scalar
        # residue sum on three BLAS kernels; abs=0: alpha ~ 5e-8 m/N)
        np.testing.assert_allclose(got, alpha_array(TABLE1, v, Om), rtol=1e-12)
        assert complex(got[0]) == pytest.approx(alpha_residues(TABLE1, v, 0.0), rel=1e-12, abs=0)
        # upper (xi >= 0) and lower (xi < 0) closures meet: alpha is C^2 at xi = 0
        for eps in (1e-9, -1e-9):
            np.testing.assert_allclose(alpha_offset(TABLE1, v, eps, Om), got, rtol=1e-8)


def test_roots_split_two_and_two():
    k = dispersion_roots_array(TABLE1, 100.0, np.array([0.0, 255.0, 1e4, -1e3]))
    assert np.all(k[:, :2].imag < 0) and np.all(k[:, 2:].imag > 0)


def test_broadcasting_over_omega_and_xi():
    Om, xi = np.linspace(0, 2e3, 5), np.array([[0.0], [2.5], [-2.5]])
    table = alpha_offset(TABLE1, 100.0, xi, Om)
    assert table.shape == (3, 5)
    for i in range(3):
        for j in range(5):
            assert table[i, j] == pytest.approx(complex(alpha_offset(TABLE1, 100.0, xi[i, 0], Om[j])),
                                                rel=1e-13, abs=0)  # vectorised, same arithmetic: exact


def test_hetenyi_limit():
    # v = 0, G_P = 0, c = 0, Omega = 0 is exactly Hetényi's problem: round-off only (1e-12)
    x = np.linspace(-12.0, 12.0, 97)
    w_ref, M_ref = hetenyi(WINKLER, x)
    b = foundation_wavenumber(WINKLER)
    np.testing.assert_allclose(deflection_line(WINKLER, 0.0, x), w_ref, rtol=0, atol=1e-12 * w_ref.max())
    np.testing.assert_allclose(moment_line(WINKLER, 0.0, x), M_ref, rtol=0, atol=1e-12 * M_ref.max())
    # (measured 1.7e-16 and exact; abs=0: the deflection is ~1e-8 m/N)
    assert deflection_line(WINKLER, 0.0, 0.0) == pytest.approx(b / (2 * WINKLER.K0), rel=1e-13, abs=0)
    assert moment_line(WINKLER, 0.0, 0.0) == pytest.approx(1 / (4 * b), rel=1e-13, abs=0)
    # v -> 0 with the damping on: the correction is O(c v), 1e-6 at v = 1e-3 m/s (measured 1e-9)
    damped = TrackParams(G_P=0.0)
    np.testing.assert_allclose(deflection_line(damped, 1e-3, x), w_ref, rtol=0, atol=1e-6 * w_ref.max())


def test_asymmetry_direction_and_symmetry_limits():
    a = np.array([1.0, 2.5, 5.0])
    lead, trail = deflection_line(TABLE1, 100.0, a), deflection_line(TABLE1, 100.0, -a)
    assert np.all(trail > lead)  # the bowl lags behind the load: a trailing point deflects more
    assert np.all((trail - lead) / lead > 5e-3)  # 0.8 %, 2.5 %, 6.9 % (measured)
    # v = 0 or c = 0 make D even in k: exactly symmetric (round-off 1e-13)
    for params, v in ((TABLE1, 0.0), (TrackParams(c=0.0), 100.0)):
        np.testing.assert_allclose(deflection_line(params, v, -a), deflection_line(params, v, a),
                                   rtol=1e-13)


def test_direction_convention_pinned_by_the_modal_green_function():
    """int_0^inf h(xi, s) ds = alpha(0; v, xi), h(xi, s) = g(xi + v s, s) from wavenumber modes.

    A 10x damped track keeps the window short (h ~ e^{-130 s}); the asymmetry there is 28 %,
    the Simpson integral (dense over the first 5 ms, where the Euler–Bernoulli precursor
    chirps) is good to 5e-5 (measured), so 2e-4 pins which side is which."""
    params, v = TrackParams(c=15.6e3), 100.0
    s1, s2 = np.linspace(0.0, 0.005, 401), np.linspace(0.005, 0.25, 401)
    for xi in (2.5, -2.5):
        integral = sum(simpson(green_function_modal_offset(params, v, xi, s), x=s) for s in (s1, s2))
        assert integral == pytest.approx(deflection_line(params, v, xi), rel=2e-4)
    assert deflection_line(params, v, -2.5) > 1.2 * deflection_line(params, v, 2.5)


def test_modal_offset_green_function():
    t = np.linspace(0.002, 0.6, 12)
    # at xi = 0 it is green_function_modal (the same quadrature): round-off
    np.testing.assert_allclose(green_function_modal_offset(TABLE1, 100.0, 0.0, t),
                               green_function_modal(TABLE1, 100.0, t), rtol=1e-12, atol=0)
    # against an exponential-window FFT of alpha(Omega; v, xi) (dt = 1e-5 s, eta T = 2: on Table 1
    # h has decayed by e^{-13 x 1.2} before it wraps, so a weak window suffices and amplifies
    # errors only by e^2).  5e-5 of max|h|: the FFT truncates the oscillating Omega^{-3/2} tail of
    # alpha at 3e5 rad/s, a Gibbs error largest near t = 0 (measured 2.2e-5 at t = 2 ms)
    n, t_max, eta = 60001, 0.6, 2.0 / 0.6
    dt = t_max / (n - 1)
    Om = 2 * math.pi * np.fft.fftfreq(2 * (n - 1), d=dt) - 1j * eta
    tt = np.arange(n) * dt
    idx = np.linspace(200, n - 1, 15).astype(int)
    for xi in (2.5, -2.5):
        h = np.fft.ifft(alpha_offset(TABLE1, 100.0, xi, Om)).real[:n] / dt * np.exp(eta * tt)
        hm = green_function_modal_offset(TABLE1, 100.0, xi, tt[idx])
        assert np.abs(hm - h[idx]).max() <= 5e-5 * np.abs(h).max()


def test_receptance_matrix():
    a = [0.0, 2.5, 18.0, 20.5]
    A = receptance_matrix(TABLE1, 100.0, a)
    assert A.shape == (4, 4)
    # the matrix from the same line function: round-off (measured <= 1e-14 relative)
    np.testing.assert_allclose(np.diag(A), alpha0(TABLE1, 100.0), rtol=1e-12)
    # A_ij = alpha(xi_i - xi_j), xi = -a: contact 2 (trailing) feels contact 1 through alpha(-2.5)
    assert A[1, 0] == pytest.approx(float(deflection_line(TABLE1, 100.0, -2.5)), rel=1e-13, abs=0)
    assert A[0, 1] == pytest.approx(float(deflection_line(TABLE1, 100.0, 2.5)), rel=1e-13, abs=0)
    assert A[1, 0] > A[0, 1]
    A0 = receptance_matrix(TABLE1, 0.0, a)
    np.testing.assert_allclose(A0, A0.T, rtol=1e-13)  # v = 0: an even line, exactly symmetric (measured)
    for bad in ([1.0, 2.0], [0.0, -1.0], [0.0, math.nan], []):
        with pytest.raises(ValueError, match="trailing"):
            receptance_matrix(TABLE1, 100.0, bad)
    with pytest.raises(ValueError, match="`v`"):
        receptance_matrix(TABLE1, 700.0, a)
