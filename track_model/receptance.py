"""Moving-load receptance of the rail (paper Eqs. 4–6).

Sign convention (moving coordinate s = x - v t, w(s, t) = W(s) e^{i Omega t},
W(s) = (1/2pi) int W^(k) e^{i k s} dk):

    D(k; Omega, v) = EI k^4 + (K1 - rho v^2) k^2 + (2 rho Omega v - i c v) k
                     + (K0 - rho Omega^2 + i c Omega)

    alpha(Omega; v) = (1/2pi) int_R dk / D(k)      [m/N]

alpha(0; v) = I(v)/2pi of Eq. 6: the steady deflection under a unit constant load
moving at v.  The paper's frequency variable is omega = k v; its Eq. 6 integrand is
v^4/D~(omega) with the conjugate sign of the damping term, which leaves the (real)
integral unchanged.
"""
from __future__ import annotations

import math

import numpy as np

from .params import TrackParams, check_speed

#: Roots closer to the real axis than this (relative to the foundation wavenumber beta)
#: make the residue split into upper/lower half plane ambiguous.
_REAL_AXIS_TOL = 1e-9


def foundation_wavenumber(params: TrackParams) -> float:
    """beta = (K0/(4 EI))^(1/4) [1/m], the classical Winkler wavenumber."""
    return (params.K0 / (4.0 * params.EI)) ** 0.25


def dispersion_coefficients(params: TrackParams, v: float, Omega: complex = 0.0) -> np.ndarray:
    """Coefficients of D(k) in descending powers of k (see module docstring)."""
    rho, c = params.rho, params.c
    return np.array(
        [
            params.EI,
            0.0,
            params.K1 - rho * v * v,
            2.0 * rho * Omega * v - 1j * c * v,
            params.K0 - rho * Omega * Omega + 1j * c * Omega,
        ],
        dtype=complex,
    )


def dispersion_roots(params: TrackParams, v: float, Omega: complex = 0.0) -> np.ndarray:
    """The four complex roots k_j of D(k) = 0 [1/m]."""
    return np.roots(dispersion_coefficients(params, v, Omega))


def alpha_residues(params: TrackParams, v: float, Omega: complex = 0.0) -> complex:
    """alpha(Omega; v) [m/N] by residues: i * sum over roots in the upper half plane of 1/D'(k_j).

    The contour is closed in the upper half plane (D ~ k^4, so the arc vanishes).
    Raises ``ValueError`` if a root lies on the real axis (undamped radiation or v >= v_cr).
    """
    v = check_speed(params, v)
    coeffs = dispersion_coefficients(params, v, Omega)
    roots = np.roots(coeffs)
    beta = foundation_wavenumber(params)
    if np.any(np.abs(roots.imag) < _REAL_AXIS_TOL * beta):
        raise ValueError(
            "receptance undefined: a dispersion root lies on the real wavenumber axis "
            f"(v = {v} m/s, Omega = {Omega} rad/s); add damping `c` > 0"
        )
    dcoeffs = np.polyder(coeffs)
    upper = roots[roots.imag > 0]
    return complex(1j * np.sum(1.0 / np.polyval(dcoeffs, upper)))


def alpha0(params: TrackParams, v: float) -> float:
    """Steady receptance alpha(0; v) = I(v)/2pi [m/N] (Eq. 5–6), by residues."""
    return alpha_residues(params, v, 0.0).real


def receptance_integral(params: TrackParams, v: float) -> float:
    """The paper's I(v) of Eq. 6 [m/N * 2pi]: I = 2pi alpha(0; v)."""
    return 2.0 * math.pi * alpha0(params, v)


def alpha_quadrature(
    params: TrackParams,
    v: float,
    Omega: float = 0.0,
    eta: float | None = None,
    epsrel: float = 1e-12,
) -> complex:
    """alpha(Omega; v) [m/N] by direct numerical quadrature of Eq. 6 (exponential window).

    The wavenumber integral is evaluated along the shifted line k - i*eta/v (for
    v > 0), i.e. the paper's frequency variable omega = k v moved to omega - i*eta: the
    exponential window method of Kausel & Roësset (1992).  At the load point x = v t
    the window factor e^{eta t} cancels against the phase of Eq. 4, so the windowed
    integral equals the real-line one as long as the line does not cross a root of D
    (Cauchy).  The default eta is a tenth of beta*v for Omega = 0, well inside the
    pole-free strip for the paper's parameters below ~0.99 v_cr; the tests vary it.
    For Omega != 0 a root can lie much closer to the real axis (~0.02 beta for Table 1),
    so the default there is eta = 0 (the real line); pass eta explicitly to shift.
    This evaluation shares no code with :func:`alpha_residues`.
    """
    from scipy import integrate  # not at import: scipy.integrate crashes Py_Finalize of embedded hosts

    v = check_speed(params, v)
    beta = foundation_wavenumber(params)
    if eta is None:
        eta = 0.1 * beta * v if Omega == 0 else 0.0
    shift = eta / v if v > 0 else 0.0
    EI, K1, K0, rho, c = params.EI, params.K1, params.K0, params.rho, params.c

    def D(k: complex) -> complex:
        return (
            EI * k**4
            + (K1 - rho * v * v) * k**2
            + (2.0 * rho * Omega * v - 1j * c * v) * k
            + (K0 - rho * Omega * Omega + 1j * c * Omega)
        )

    def f_re(s: float) -> float:
        return (1.0 / D(beta * s - 1j * shift)).real

    def f_im(s: float) -> float:
        return (1.0 / D(beta * s - 1j * shift)).imag

    # Break points at the peaks of |1/D| on the real axis (the near-resonant wavenumbers).
    kp2 = (rho * v * v - K1) / (2.0 * EI)
    breaks = [0.0]
    if kp2 > 0:
        sp = math.sqrt(kp2) / beta
        breaks = [-sp, 0.0, sp]
    edges = [-np.inf, *breaks, np.inf]
    total = 0j
    for a, b in zip(edges[:-1], edges[1:]):
        for fun, unit in ((f_re, 1.0), (f_im, 1j)):
            val, _ = integrate.quad(fun, a, b, epsabs=0.0, epsrel=epsrel, limit=500)
            total += unit * val
    return complex(total * beta / (2.0 * math.pi))
