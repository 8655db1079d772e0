"""Independent monolithic reference for the paper's Fig. 5 validation case (Section 3, Fig. 4–5).

Nothing from the package's physics is imported: only :class:`track_model.params.TrackParams`
for the parameter values.  Every equation is written out here with numpy/scipy.

Problem (SI units; deflections positive downward; contact force P positive in compression)
------------------------------------------------------------------------------------------
Rail: Euler–Bernoulli beam on a Pasternak (K1 = G_P H_P) and viscous Winkler (K0, c) layer::

    EI w'''' - K1 w'' + K0 w + c w_t + rho w_tt = P(t) delta(x - x_s - v t)

Oscillator (paper Fig. 4): mass m1 on a spring k1 (optionally a parallel dashpot c1, zero in
Fig. 5) whose massless lower end stays in permanent contact with the rail::

    m1 w1'' = m1 g - P,    P = k1 (w1 - w0) + c1 (w1' - w0'),    w0(t) = w(x_s + v t, t).

Everything starts at rest with zero deflections; gravity m1 g acts on the mass from t = 0.
The paper normalises by w_static = m1 g alpha0 with alpha0 = alpha(0; v) the steady deflection
under a unit constant load moving at v (:func:`quasi_static_alpha0`).

Method
------
*Infinite rail -> long finite beam.*  The infinite rail is replaced by a simply supported beam of
length ``L``; the load starts at ``x_s`` (by default centred so that the trajectory
[x_s, x_s + v t_end] is equidistant from both ends) and sine modes phi_n = sin(k_n x),
k_n = n pi / L, give per unit length of modal coordinate::

    rho q_n'' + c q_n' + s_n q_n = (2/L) phi_n(x_s + v t) P(t),   s_n = EI k_n^4 + K1 k_n^2 + K0,

i.e. omega_n^2 = s_n / rho.  Because rho and c are uniform, every mode decays at the same rate
c/(2 rho) = 13 1/s (Table 1): any free wave is attenuated by exp(-13 tau) after travelling
for a time tau.

*Why the ends do not matter.*  A wave reflected at an end can only be back at the load by
t_end = 0.6 s if it has covered at least 2 d (d = distance from the trajectory to the nearer
end; d = 220 m for the defaults) in tau <= 0.6 s, i.e. if its group velocity
c_g(k) = (2 EI k^3 + K1 k) / (rho omega(k)) (:func:`bending_group_velocity`) is at least
2 d / 0.6 s = 733 m/s, which for G_P = 0 means k >= 1.26 rad/m, omega >= 578 rad/s (92 Hz).
The wheel–rail force is a smooth step (P ~ k1 g t^2 / 2 at the start) ringing at the coupled
frequency Omega* = 60.6 rad/s, below the radiation threshold of the moving load, so only the
onset radiates; P ~ m1 g (1 - cos Omega* t) has a spectral density at omega >> Omega* of
order (Omega*/omega)^2 ~ 1 % of its static part at 578 rad/s, the rail receptance at such
wavenumbers is a fraction of alpha0, and the foundation damping takes a further
exp(-13 tau) ~ e^(-7.8) ~ 4e-4 off the slowest of those waves (tau ~ 0.6 s); faster (shorter)
waves are excited still less.  Measured (max change of the normalised
w0, w1 over the run, modes scaled with L): 1.0e-5 for L = 500 m (the default) -> 250 m
(d = 95 m) and 1.3e-6 for 500 m -> 1000 m.

*Modal truncation with a static correction.*  Modes up to k_max = 2 pi rad/m (1 m wavelength;
``n_modes = 2 L/m`` by default) are integrated dynamically.  The truncated modes have
omega_n >= 12 900 rad/s, far above every forcing frequency (k v <= 630 rad/s and the oscillator),
so they respond quasi-statically: they are kept as a massless residual flexibility
R = (2/L) sum_{n>N} sin^2(k_n x) / s_n ~ (1/pi) int_{k_N + pi/2L}^inf dk / s(k) in series at the
contact point (the oscillating part of sin^2 contributes ~1e-6 alpha0 away from the ends and is
dropped).  Without it the truncation error decays only like 0.21 / k_max^3 (relative to
alpha0) and, through the shift of the coupled frequency, needs k_max ~ 15 rad/m (2 400 modes
at L = 500 m) for 1e-3; with it
``n_modes = 1000`` (L = 500 m) is converged to 2e-5 (1.7e-5 change for 1500 modes, 1.9e-5
for 2000).

*Time stepping.*  The modal equations and the oscillator are advanced together by the
trapezoidal rule (Newmark average acceleration; for a linear mode it is the bilinear map, so its
accuracy is set by the forcing frequencies, not by omega_n, and it is unconditionally stable).
The load P_{n+1} couples the modes only through the rank-one term (2/L) phi(t_{n+1}) P_{n+1} and
the contact deflection phi(t_{n+1})^T q_{n+1}; eliminating the modes (Sherman–Morrison of the
diagonal-plus-rank-one step matrix) leaves one scalar equation for P_{n+1}, so a step costs
O(n_modes).  The scheme is second order (error ratio 4.0 per halving, 3e-4 at dt = 1e-4 s);
by default the results at dt and dt/2 are combined by Richardson extrapolation
(4 f(dt/2) - f(dt)) / 3, which reduces the error at dt = 1e-4 s to < 1e-6 (6e-8 change for
dt = 5e-5 s).

Defaults and cost
-----------------
``length = 500 m``, load centred (x_s = 220 m), ``n_modes = 1000``, ``dt = 1e-4 s`` with
Richardson (6 000 + 12 000 steps of 1000 modes): about 0.7 s on one core.  Estimated
error in the normalised w0, w1 (max over 0 <= t <= 0.6 s): ~2e-5 (dominated by the modes,
mostly as a phase drift of the ringing).

Reference values (w_bar = w / (m1 g alpha0), alpha0 = 7.974192e-8 m/N, w_static = 8.800e-4 m)
-------------------------------------------------------------------------------------------
Converged values (L = 1000 m, 4000 modes, dt = 5e-5 s with Richardson; the defaults reproduce
them to <= 2e-5), also in ``FIG5_REFERENCE_VALUES`` and ``FIG5_REFERENCE_MAX``::

    t [s]   w0_bar     w1_bar
    0.1     0.020905   0.142229
    0.2     0.119232   0.420057
    0.3     0.258091   0.815632
    0.4     0.428397   1.304084
    0.5     0.620325   1.856882
    0.6     0.823280   2.443467
    max     2.020464   5.945709    (first peak, t = 0.0520 s / 0.0518 s; min w0_bar = -0.0075)

The response rings at the coupled frequency 60.57 rad/s (period 0.1037 s, so the samples at
multiples of 0.1 s drift through the cycle) and decays slowly (0.2155 1/s, through the
foundation damping) about the moving steady state w0_bar = 1, w1_bar = 1 + 1/(k1 alpha0) = 2.991;
both agree with the complex root of m1 Omega^2 (1/k1 + alpha(Omega; v)) = 1.
"""
from __future__ import annotations

import functools
import math
from typing import Dict, Optional, Tuple

import numpy as np
from scipy import integrate

from track_model.params import TrackParams

from .finite_beam_modes import residual_flexibility, track_constants, trapezoid_run

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_LENGTH",
    "DEFAULT_K_MAX",
    "FIG5_REFERENCE_VALUES",
    "FIG5_REFERENCE_MAX",
    "bending_group_velocity",
    "critical_velocity",
    "default_n_modes",
    "fig5_reference",
    "fig5_normalised",
    "quasi_static_alpha0",
    "residual_flexibility",
]

#: Default beam length [m]: the load trajectory (60 m) is 220 m from either end.
DEFAULT_LENGTH: float = 500.0
#: Default (coarse) time step [s]; with Richardson the run is also done at DEFAULT_DT / 2.
DEFAULT_DT: float = 1e-4
#: Highest wavenumber integrated dynamically by default [rad/m] (1 m wavelength).
DEFAULT_K_MAX: float = 2.0 * math.pi

#: Converged w0_bar, w1_bar of Fig. 5 at t = 0.1 ... 0.6 s (see module docstring).
FIG5_REFERENCE_VALUES: Dict[float, Tuple[float, float]] = {
    0.1: (0.020905, 0.142229),
    0.2: (0.119232, 0.420057),
    0.3: (0.258091, 0.815632),
    0.4: (0.428397, 1.304084),
    0.5: (0.620325, 1.856882),
    0.6: (0.823280, 2.443467),
}
#: Max over 0 <= t <= 0.6 s of (w0_bar, w1_bar) (converged; attained at the first peak).
FIG5_REFERENCE_MAX: Tuple[float, float] = (2.020464, 5.945709)


# --------------------------------------------------------------------------------------
# Track properties computed independently of the package
# --------------------------------------------------------------------------------------
def critical_velocity(params: TrackParams) -> float:
    """Critical velocity sqrt((K1 + 2 sqrt(EI K0)) / rho) [m/s] of the undamped rail."""
    EI, K1, K0, _, rho = track_constants(params)
    return math.sqrt((K1 + 2.0 * math.sqrt(EI * K0)) / rho)


def quasi_static_alpha0(params: TrackParams, v: float) -> float:
    """Steady deflection under a unit constant load moving at ``v`` [m/s], alpha(0; v) [m/N].

    In the moving frame s = x - v t the steady deflection is W(s) = (1/2pi) int e^{iks} dk / D(k)
    with D(k) = EI k^4 + (K1 - rho v^2) k^2 - i c v k + K0.  At s = 0 the imaginary part of
    1/D is odd in k, so

        alpha0 = (1/pi) int_0^inf A / (A^2 + (c v k)^2) dk,   A = EI k^4 + (K1 - rho v^2) k^2 + K0,

    evaluated by adaptive quadrature (scipy.integrate.quad) on [0, 1/beta] and [1/beta, inf)
    with beta = (K0/(4 EI))^(1/4).  Requires 0 <= v < v_cr.
    """
    v = float(v)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"`v` must be finite and >= 0 m/s, got {v!r}")
    v_cr = critical_velocity(params)
    if v >= v_cr:
        raise ValueError(f"`v` must be < v_cr = {v_cr:.6g} m/s, got {v!r}")
    EI, K1, K0, c, rho = track_constants(params)
    b2 = K1 - rho * v * v
    cv = c * v

    def integrand(k: float) -> float:
        A = (EI * k * k + b2) * k * k + K0
        return A / (A * A + (cv * k) ** 2)

    k_split = 1.0 / (K0 / (4.0 * EI)) ** 0.25
    opts = dict(epsabs=0.0, epsrel=1e-12, limit=400)
    i1 = integrate.quad(integrand, 0.0, k_split, **opts)[0]
    i2 = integrate.quad(integrand, k_split, np.inf, **opts)[0]
    return (i1 + i2) / math.pi


def bending_group_velocity(params: TrackParams, k: np.ndarray | float) -> np.ndarray:
    """Group velocity d omega / dk [m/s] of free rail waves at wavenumber ``k`` [rad/m].

    omega(k)^2 = (EI k^4 + K1 k^2 + K0) / rho (damping neglected), so
    c_g = (2 EI k^3 + K1 k) / (rho omega).  It vanishes at k = 0 (cut-off) and grows ~ 2
    sqrt(EI/rho) k for short waves.
    """
    EI, K1, K0, _, rho = track_constants(params)
    k = np.asarray(k, dtype=float)
    omega = np.sqrt((EI * k**4 + K1 * k**2 + K0) / rho)
    return (2.0 * EI * k**3 + K1 * k) / (rho * omega)


def default_n_modes(length: float, k_max: float = DEFAULT_K_MAX) -> int:
    """Number of sine modes k_n = n pi / L up to ``k_max`` [rad/m] on a beam of ``length`` [m]."""
    return int(math.ceil(k_max * length / math.pi - 1e-9))


def _check_pos(name: str, value: float, unit: str, allow_zero: bool = False) -> float:
    """Return ``float(value)`` if finite and > 0 (>= 0 with ``allow_zero``), else ValueError."""
    x = float(value)
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be finite and {rng} {unit}, got {value!r}")
    return x


@functools.lru_cache(maxsize=32)
def _cached_reference(
    params: TrackParams,
    v: float,
    m1: float,
    k1: float,
    c1: float,
    g: float,
    t_end: float,
    dt: float,
    length: float,
    n_modes: int,
    x_start: float,
    static_correction: bool,
    richardson: bool,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    h = t_end / n_steps
    args = (params, v, m1, k1, c1, g)
    tail = (length, n_modes, x_start, static_correction)
    w0, w1, P = trapezoid_run(*args, n_steps, h, *tail)
    if richardson:
        f0, f1, fP = trapezoid_run(*args, 2 * n_steps, 0.5 * h, *tail)
        w0 = (4.0 * f0[::2] - w0) / 3.0
        w1 = (4.0 * f1[::2] - w1) / 3.0
        P = (4.0 * fP[::2] - P) / 3.0
    t = np.arange(n_steps + 1) * h
    out = (t, w0, w1, P)
    for a in out:
        a.setflags(write=False)
    return out


def fig5_reference(
    params: TrackParams = TrackParams(G_P=0.0),
    v: float = 100.0,
    m1: float = 1125.0,
    k1: float = 6.3e6,
    g: float = 9.81,
    t_end: float = 0.6,
    dt: float = DEFAULT_DT,
    length: float = DEFAULT_LENGTH,
    n_modes: Optional[int] = None,
    *,
    c1: float = 0.0,
    x_start: Optional[float] = None,
    static_correction: bool = True,
    richardson: bool = True,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Monolithic finite-beam reference for the moving single-mass oscillator (Fig. 4–5).

    Parameters
    ----------
    params : track parameters (Table 1 with G_P = 0 for Fig. 5; K1 = G_P H_P is honoured).
    v : load speed [m/s].      m1 : oscillator mass [kg].      k1 : its spring [N/m].
    g : gravity [m/s^2], applied suddenly at t = 0.      t_end : end time [s].
    dt : time step [s] (reduced if needed so that t_end is a whole number of steps); with
        ``richardson`` the run is repeated at dt/2 and extrapolated, output stays on the dt grid.
    length : beam length L [m].
    n_modes : number of sine modes; default ``default_n_modes(length)`` (k_max = 2 pi rad/m).
    c1 : optional dashpot [N s/m] in parallel with k1 (0 in Fig. 5).
    x_start : initial load position [m]; default centres the trajectory, (L - v t_end) / 2.
    static_correction : add the residual flexibility of the truncated modes (recommended).
    richardson : combine dt and dt/2 runs, (4 f(dt/2) - f(dt)) / 3.

    Returns
    -------
    (t [s], w0 [m], w1 [m], P [N]) : time grid and the rail deflection under the load, the
    mass displacement (both positive downward) and the contact force (positive in
    compression).  Normalise by ``m1 * g * quasi_static_alpha0(params, v)`` for Fig. 5.
    The arrays are fresh copies (results are cached per parameter set).
    """
    v = _check_pos("v", v, "m/s", allow_zero=True)
    m1 = _check_pos("m1", m1, "kg")
    k1 = _check_pos("k1", k1, "N/m")
    c1 = _check_pos("c1", c1, "N.s/m", allow_zero=True)
    g = _check_pos("g", g, "m/s^2", allow_zero=True)
    t_end = _check_pos("t_end", t_end, "s")
    dt = _check_pos("dt", dt, "s")
    length = _check_pos("length", length, "m")
    if dt > t_end:
        raise ValueError(f"`dt` = {dt} s must not exceed `t_end` = {t_end} s")
    if n_modes is None:
        n_modes = default_n_modes(length)
    if int(n_modes) != n_modes or n_modes < 1:
        raise ValueError(f"`n_modes` must be a positive integer, got {n_modes!r}")
    travel = v * t_end
    if x_start is None:
        x_start = 0.5 * (length - travel)
    x_start = float(x_start)
    if not (0.0 < x_start and x_start + travel < length):
        raise ValueError(
            f"the load trajectory [{x_start}, {x_start + travel}] m must lie inside the beam "
            f"(0, {length}) m; increase `length`"
        )
    res = _cached_reference(
        params, v, m1, k1, c1, g, t_end, dt, length, int(n_modes), x_start,
        bool(static_correction), bool(richardson),
    )
    return tuple(np.array(a) for a in res)  # type: ignore[return-value]


def fig5_normalised(
    params: TrackParams = TrackParams(G_P=0.0),
    v: float = 100.0,
    m1: float = 1125.0,
    g: float = 9.81,
    **kwargs,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], w0_bar [-], w1_bar [-]) of Fig. 5: :func:`fig5_reference` divided by m1 g alpha0.

    ``kwargs`` are passed on to :func:`fig5_reference` (k1, t_end, dt, length, n_modes, c1, ...).
    """
    t, w0, w1, _ = fig5_reference(params, v=v, m1=m1, g=g, **kwargs)
    w_static = m1 * g * quasi_static_alpha0(params, v)
    return t, w0 / w_static, w1 / w_static
