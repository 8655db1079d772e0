"""Moving-load receptance at an offset from the load (several contacts; paper Eqs. 1–6).

In the moving frame xi = x - v t (track_model.receptance for D and the time convention
e^{i Omega t} of Eq. 3), the steady deflection at xi per unit harmonic load P e^{i Omega t}
applied at xi = 0 is

    alpha(Omega; v, xi) = (1/2pi) int_R e^{i k xi} / D(k; Omega, v) dk          [m/N]

    D(k) = EI k^4 + (K1 - rho v^2) k^2 + (2 rho Omega v - i c v) k + (K0 - rho Omega^2 + i c Omega)

and alpha(Omega; v, 0) is the contact receptance of Eq. 4–6.  Contact i at xi_i feels the
load P_j at xi_j through alpha(Omega; v, xi_i - xi_j).

Residues.  |e^{i k xi}| = e^{-xi Im k}: for xi >= 0 the factor decays in the UPPER half plane,
so the contour is closed there (counter-clockwise, alpha = i sum_{Im k_j > 0} e^{i k_j xi} /
D'(k_j)); for xi < 0 it decays in the LOWER half plane (clockwise, alpha = -i sum_{Im k_j < 0}
...).  At xi = 0 the arc vanishes because D ~ k^4 and the upper closure is used, as in
:func:`track_model.receptance.alpha_residues`; since the residues of 1/D sum to zero both
closures agree there and alpha is continuous (C^2: the third xi-derivative jumps by 1/EI).
Below v_cr with c > 0 no root is real, and two roots lie in each half plane.

Direction.  For c = 0 and Omega = 0, D is even in k and alpha(xi) = alpha(-xi); so is it at
v = 0.  Viscous damping with v > 0 makes the bowl lag behind the load: alpha(0; v, -a) >
alpha(0; v, a) for a > 0, i.e. a TRAILING point deflects more than a leading one (the
leading wheel loads the trailing wheel more than the reverse).  The time-domain argument:
h(xi, s) = g(xi + v s, s) with g the fixed-frame Green's function; a point behind the
impulse (xi < 0) passes over the struck point at s = -xi/v while it still rings, a point
ahead moves away from it.  :func:`green_function_modal_offset` evaluates that independently.

The static deflection line of a beam on a Winkler foundation (Hetényi 1946) is the limit
v -> 0, K1 = 0, c = 0: alpha(0; 0, xi) = (beta/2K0) e^{-beta|xi|}(cos beta|xi| + sin beta|xi|).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.special import roots_legendre

from .params import TrackParams, check_speed
from .receptance import foundation_wavenumber


# -- roots on arrays --------------------------------------------------------------------------
def dispersion_roots_array(params: TrackParams, v: float, Omega: np.ndarray | complex) -> np.ndarray:
    """Roots k [1/m] of D(k; Omega, v), shape Omega.shape + (4,), ordered by Im k ascending
    (so [..., :2] are the lower and [..., 2:] the upper half-plane roots below v_cr, c > 0).
    Batched companion-matrix eigenvalues with one Newton polish of the monic quartic."""
    v = check_speed(params, v)
    Om = np.asarray(Omega, dtype=complex)
    shape, Om = Om.shape, Om.ravel()
    EI = params.EI
    b = (params.K1 - params.rho * v * v) / EI
    c1 = ((2.0 * params.rho * Om * v - 1j * params.c * v) / EI)[:, None]
    c0 = ((params.K0 - params.rho * Om * Om + 1j * params.c * Om) / EI)[:, None]
    comp = np.zeros((Om.size, 4, 4), dtype=complex)
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    comp[:, 0, 3], comp[:, 1, 3], comp[:, 2, 3] = -c0[:, 0], -c1[:, 0], -b
    k = np.linalg.eigvals(comp)
    k = k - (k**4 + b * k**2 + c1 * k + c0) / (4.0 * k**3 + 2.0 * b * k + c1)
    k = np.take_along_axis(k, np.argsort(k.imag, axis=1), axis=1)
    return k.reshape(shape + (4,))


def _residue_sum(params: TrackParams, v: float, Omega, xi, power: int) -> np.ndarray:
    """(1/2pi) int k^power e^{i k xi}/D dk by residues, broadcast over Omega and xi."""
    k = dispersion_roots_array(params, v, Omega)  # Omega.shape + (4,)
    xi = np.asarray(xi, dtype=float)
    shape = np.broadcast_shapes(k.shape[:-1], xi.shape)
    k = np.broadcast_to(k, shape + (4,))
    x = np.broadcast_to(xi, shape)[..., None]
    b = (params.K1 - params.rho * v * v) / params.EI
    c1 = np.broadcast_to(
        ((2.0 * params.rho * np.asarray(Omega, complex) * v - 1j * params.c * v) / params.EI),
        shape)[..., None]
    dD = params.EI * (4.0 * k**3 + 2.0 * b * k + c1)
    upper = x >= 0.0
    # upper roots for xi >= 0 (closure counter-clockwise, +i), lower ones for xi < 0 (-i)
    sel = np.where(upper, [False, False, True, True], [True, True, False, False])
    expo = np.where(sel, 1j * k * x, -np.inf)  # e^{i k xi} of the unused roots -> 0
    terms = np.where(sel, k**power * np.exp(expo) / dD, 0.0)
    return np.where(upper[..., 0], 1j, -1j) * terms.sum(axis=-1)


def _check_xi(xi) -> np.ndarray:
    x = np.asarray(xi, dtype=float)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"`xi` must be finite (m), got {xi!r}")
    return x


def alpha_offset(
    params: TrackParams, v: float, xi: np.ndarray | float, Omega: np.ndarray | complex = 0.0
) -> np.ndarray:
    """alpha(Omega; v, xi) [m/N] by residues (module docstring), broadcast over xi [m] and
    Omega [rad/s] (real, or complex with Im Omega < 0 for the exponential window); xi > 0 is
    ahead of the load.  alpha_offset(p, v, 0, Om) equals green.alpha_array(p, v, Om)."""
    v = check_speed(params, v)
    return _residue_sum(params, v, Omega, _check_xi(xi), 0)


def moment_offset(
    params: TrackParams, v: float, xi: np.ndarray | float, Omega: np.ndarray | complex = 0.0
) -> np.ndarray:
    """Bending moment per unit load [N.m/N = m]: M = -EI w'' = EI (1/2pi) int k^2 e^{i k xi}/D dk
    (sagging positive under a downward load; the k^2/D ~ k^-2 integrand still lets the arc
    vanish).  Hetényi's limit under the load: 1/(4 beta)."""
    v = check_speed(params, v)
    return params.EI * _residue_sum(params, v, Omega, _check_xi(xi), 2)


def deflection_line(params: TrackParams, v: float, xi: np.ndarray | float) -> np.ndarray:
    """Steady deflection per unit constant load moving at v [m/N], alpha(0; v, xi) (real)."""
    return alpha_offset(params, v, xi).real


def moment_line(params: TrackParams, v: float, xi: np.ndarray | float) -> np.ndarray:
    """Steady bending moment per unit constant load moving at v [m], real."""
    return moment_offset(params, v, xi).real


def check_trailing(trailing) -> np.ndarray:
    """Validate trailing distances a_i [m] (contact 1 leads: a_1 = 0, a_i >= 0)."""
    a = np.asarray(trailing, dtype=float).ravel()
    if a.size < 1 or not np.all(np.isfinite(a)) or np.any(a < 0) or a[0] != 0.0:
        raise ValueError(
            "`trailing` must be distances a_i >= 0 m behind contact 1 with a_1 = 0, "
            f"got {trailing!r}")
    return a


def receptance_matrix(params: TrackParams, v: float, trailing) -> np.ndarray:
    """A(v) [m/N] with A_ij = alpha(0; v, xi_i - xi_j), xi_i = -a_i (quasi-static Eq. 5 for
    several contacts: u = A P).  Symmetric only for v = 0 or c = 0."""
    a = check_trailing(trailing)
    xi = -a
    return deflection_line(params, v, xi[:, None] - xi[None, :])


# -- independent quadrature ---------------------------------------------------------------------
def alpha_offset_quadrature(
    params: TrackParams, v: float, xi: float, Omega: float = 0.0, epsrel: float = 1e-11
) -> complex:
    """alpha(Omega; v, xi) [m/N] by direct quadrature on the real k axis (shares no code with
    the residues).  Folding k -> -k, with F(k) = 1/D(k) and G(k) = 1/D(-k):

        2 pi alpha = int_0^inf cos(k xi) (F + G) + i sin(k xi) (F - G) dk.

    [0, k_b] is split at the peaks of |1/D| and integrated with the cos/sin weight (QUADPACK
    QAWO); [k_b, inf) with QAWF (Fourier integral, cycle by cycle with epsilon extrapolation),
    or plain QAGI for xi = 0.  Real Omega only (a root may come close to the real axis:
    the peaks are break points)."""
    # deferred: scipy.integrate crashes Py_Finalize of embedded hosts (as in receptance.py)
    from scipy import integrate

    v = check_speed(params, v)
    xi, Omega = float(xi), float(Omega)
    EI, K1, K0, rho, c = params.EI, params.K1, params.K0, params.rho, params.c
    beta = foundation_wavenumber(params)

    def D(k):
        return (EI * k**4 + (K1 - rho * v * v) * k**2 + (2.0 * rho * Omega * v - 1j * c * v) * k
                + (K0 - rho * Omega * Omega + 1j * c * Omega))

    parts = (  # (function of k, weight, unit): cos(F+G) and i sin(F-G), real and imaginary
        (lambda k: (1 / D(k) + 1 / D(-k)).real, "cos", 1.0),
        (lambda k: (1 / D(k) + 1 / D(-k)).imag, "cos", 1j),
        (lambda k: (1 / D(k) - 1 / D(-k)).real, "sin", 1j),
        (lambda k: (1 / D(k) - 1 / D(-k)).imag, "sin", -1.0),
    )
    # peaks of |1/D| on the real axis: real parts of the roots of the undamped D, and k = Omega/v
    und = np.roots([EI, 0.0, K1 - rho * v * v, 2.0 * rho * Omega * v, K0 - rho * Omega**2])
    peaks = [abs(r.real) for r in und] + ([abs(Omega) / v] if v > 0 else [])
    k_b = 4.0 * beta + 2.0 * max(peaks)
    edges = np.unique(np.r_[0.0, [p for p in peaks if 0 < p < k_b], k_b])
    tiny = 1e-13 * beta / K0  # absolute floor: 1e-13 of the alpha scale beta/K0 (QAWF needs one)
    total = 0j
    for fun, wt, unit in parts:
        if xi == 0.0 and wt == "sin":
            continue
        for lo, hi in itertools.pairwise(edges):
            if xi == 0.0:
                val = integrate.quad(fun, lo, hi, epsabs=tiny, epsrel=epsrel, limit=400)[0]
            else:
                val = integrate.quad(fun, lo, hi, weight=wt, wvar=xi, epsabs=tiny,
                                     epsrel=epsrel, limit=400)[0]
            total += unit * val
        if xi == 0.0:
            val = integrate.quad(fun, k_b, np.inf, epsabs=tiny, epsrel=epsrel, limit=400)[0]
        else:
            val = integrate.quad(fun, k_b, np.inf, weight=wt, wvar=abs(xi), epsabs=tiny,
                                 limlst=200)[0]
            val *= -1.0 if (wt == "sin" and xi < 0) else 1.0  # sin is odd in xi
        total += unit * val
    return complex(total / (2.0 * math.pi))


# -- independent time-domain Green's function at an offset ------------------------------------------
_GL_ORDER = 12  # Gauss–Legendre points per panel
_PHASE_PER_PANEL = 0.75  # rad of oscillation a panel may span (~1e-8 relative, as in green.py)


def _modal_h_offset(params: TrackParams, v: float, xi: float, t: float,
                    xg: np.ndarray, wg: np.ndarray) -> float:
    rho, EI, K1, K0 = params.rho, params.EI, params.K1, params.K0
    gamma = params.c / (2.0 * rho)
    beta = foundation_wavenumber(params)
    a = math.sqrt(EI / rho)
    X = xi + v * t  # fixed-frame distance from the struck point [m]

    def wd(k):
        return np.sqrt(((EI * k**4 + K1 * k**2 + K0) / rho - gamma**2) + 0j)

    # beyond the stationary point of wd t - k X (k_s ~ |X|/(2 a t)), two integrations by parts
    K = max(8.0 * beta, 14.0 / math.sqrt(a * t), 2.0 * abs(X) / (2.0 * a * t) + 4.0 * beta)
    n_phase = int((abs(wd(K)) * t + K * abs(X)) / _PHASE_PER_PANEL) + 2
    edges = np.unique(np.concatenate((K * np.sqrt(np.linspace(0.0, 1.0, n_phase)),
                                      np.linspace(0.0, K, int(max(8.0 * K / beta,
                                                  K * abs(X) / _PHASE_PER_PANEL)) + 2))))
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
    k = (mid[:, None] + half[:, None] * xg).ravel()
    w = (half[:, None] * wg).ravel()
    wk = wd(k)
    total = float(np.dot(w, (np.sin(wk * t) / wk).real * np.cos(k * X)))
    wK = wd(K).real
    dQ, d2Q = 4 * EI * K**3 + 2 * K1 * K, 12 * EI * K**2 + 2 * K1
    dw = dQ / (2 * rho * wK)
    d2w = (d2Q / (2 * rho) - dw**2) / wK
    for sgn in (1.0, -1.0):  # sin(wd t) cos(kX) = (sin(wd t + kX) + sin(wd t - kX))/2
        phi, dphi = wK * t + sgn * K * X, dw * t + sgn * X
        g = 1.0 / (wK * dphi)
        dg = -(dw * dphi + wK * d2w * t) * g * g
        total += 0.5 * (math.cos(phi) * g - math.sin(phi) * dg / dphi)
    return math.exp(-gamma * t) * total / (math.pi * rho)


def green_function_modal_offset(
    params: TrackParams, v: float, xi: float, t: np.ndarray | float
) -> np.ndarray:
    """h(xi, t) [m/(N.s)]: deflection at moving-frame offset xi [m], t [s] after a unit impulse
    at xi = 0, by wavenumber modes (no alpha used): h(xi, t) = g(xi + v t, t),
    g(x, t) = (1/pi) int_0^inf cos(k x) e^{-gamma t} sin(wd t)/(rho wd) dk (the fixed-frame
    Green's function of Eq. 1).  Generalises green.green_function_modal (xi = 0); the
    wavenumber range covers the stationary point |x|/(2 a t), a = sqrt(EI/rho), so the cost
    grows as t -> 0 for xi != 0 (the Euler–Bernoulli precursor).  h = 0 for t <= 0."""
    v = check_speed(params, v)
    xi = float(_check_xi(xi))
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    xg, wg = roots_legendre(_GL_ORDER)
    out = np.array([_modal_h_offset(params, v, xi, ti, xg, wg) if ti > 0 else 0.0
                    for ti in tt.ravel()])
    return out.reshape(tt.shape) if np.ndim(t) else out.reshape(())
