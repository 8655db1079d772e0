"""Dynamic moving-load Green's function h(t) of the rail (paper Eqs. 1–6, dynamic form).

h(t) [m/(N.s)] is the rail deflection under the load, t after a unit impulse applied at
the (moving) load point, so that w0(t) = int h(t - tau) P(tau) dtau.  It is the inverse
transform (time convention e^{i Omega t}, paper Eq. 3) of the moving-point receptance

    alpha(Omega; v) = (1/2pi) int dk / D(k; Omega, v)     (track_model.receptance)

and int_0^inf h dt = alpha(0; v) = I(v)/2pi of Eq. 6.  Two independent evaluations:

* :func:`green_function_ewm` — inverse FFT of alpha with the exponential window method
  (Kausel & Roësset 1992), plus an analytic subtraction of the small-time asymptote;
* :func:`green_function_modal` — the time-domain wavenumber superposition
  h(t) = (1/2pi) int cos(k v t) g_k(t) dk, g_k the impulse response of one mode.

Small-time behaviour (Euler–Bernoulli beam): h(t) = B sqrt(t) (1 + (2/3) c2 t + O(t^2)),
see :func:`small_time_asymptote`; h(0) = 0, so the track has no instantaneous compliance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import gammainc, roots_legendre

from .params import TrackParams, check_speed
from .receptance import foundation_wavenumber

#: Default eta*t_max of the exponential window: the window e^{-eta t} is undone by e^{eta t}
#: up to e^8 ~ 3e3 at t_max (round-off and truncation amplified at most that much), while
#: the FFT period is 2 t_max, so wrap-around is damped by e^{-2*8} ~ 1e-7.
DEFAULT_ETA_T = 8.0


# -- receptance on arrays ---------------------------------------------------------------
def alpha_array(params: TrackParams, v: float, Omega: np.ndarray | complex) -> np.ndarray:
    """alpha(Omega; v) [m/N] on an array of (complex) frequencies Omega [rad/s], by residues.

    Vectorised form of :func:`track_model.receptance.alpha_residues` (batched companion-
    matrix roots, one Newton polish): alpha = i * sum over the two roots of D with the
    largest imaginary part of 1/D'(k).  Valid for c > 0 and real Omega, or any c >= 0 and
    Im Omega < 0 (the exponential window line), where no root lies on the real k axis.
    """
    v = check_speed(params, v)
    Om = np.asarray(Omega, dtype=complex)
    shape = Om.shape
    Om = Om.ravel()
    EI = params.EI
    b = (params.K1 - params.rho * v * v) / EI
    c1 = (2.0 * params.rho * Om * v - 1j * params.c * v) / EI
    c0 = (params.K0 - params.rho * Om * Om + 1j * params.c * Om) / EI
    comp = np.zeros((Om.size, 4, 4), dtype=complex)
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    comp[:, 0, 3], comp[:, 1, 3], comp[:, 2, 3] = -c0, -c1, -b
    k = np.linalg.eigvals(comp)
    c1, c0 = c1[:, None], c0[:, None]
    dpoly = 4.0 * k**3 + 2.0 * b * k + c1
    k = k - (k**4 + b * k**2 + c1 * k + c0) / dpoly  # Newton polish of the monic quartic
    order = np.argsort(k.imag, axis=1)[:, 2:]
    ku = np.take_along_axis(k, order, axis=1)
    dD = EI * (4.0 * ku**3 + 2.0 * b * ku + c1)
    return (1j * np.sum(1.0 / dD, axis=1)).reshape(shape)


def radiation_threshold(params: TrackParams, v: float) -> float:
    """Omega_c(v) = min_k (omega(k) - k v) [rad/s], omega(k)^2 = (EI k^4 + K1 k^2 + K0)/rho:
    the lowest moving-frame frequency at which the undamped track radiates waves (sqrt(K0/rho)
    at v = 0, -> 0 as v -> v_cr); alpha is sharpest there (width ~ c/2rho)."""
    v = check_speed(params, v)
    EI, K1, K0, rho = params.EI, params.K1, params.K0, params.rho

    def f(k: float) -> float:
        return math.sqrt((EI * k**4 + K1 * k**2 + K0) / rho) - k * v

    k_hi = 4.0 * (K0 / (4.0 * EI)) ** 0.25 + math.sqrt(rho * v * v / EI)
    grid = np.linspace(0.0, k_hi, 401)
    i = int(np.argmin([f(k) for k in grid]))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    return float(minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-10 * k_hi}).fun)


# -- small-time asymptote -------------------------------------------------------------------
@dataclass(frozen=True)
class SmallTimeAsymptote:
    """h(t) ~ B sqrt(t) (1 + (2/3) c2 t) for t -> 0+; alpha ~ A (iW)^{-3/2} (1 + c2/(iW)).

    B   [m/(N s^{3/2})]: 1/(sqrt(2 pi) rho^{3/4} EI^{1/4}), the free Euler–Bernoulli beam's
        point mobility — foundation, shear layer, damping and speed do not enter;
    c2  [rad/s]: -(3/2) gamma - (K1/4 + 3 rho v^2 / 8)/sqrt(EI rho), gamma = c/(2 rho).
    """

    B: float
    c2: float

    @property
    def A(self) -> float:
        """Coefficient of (i Omega)^{-3/2} in alpha [m/N (rad/s)^{3/2}]: B Gamma(3/2)."""
        return self.B * math.gamma(1.5)


def small_time_asymptote(params: TrackParams, v: float) -> SmallTimeAsymptote:
    """Leading terms of h(t) near t = 0 (from the large-Omega expansion of alpha)."""
    v = check_speed(params, v)
    B = 1.0 / (math.sqrt(2.0 * math.pi) * params.rho**0.75 * params.EI**0.25)
    gamma = params.c / (2.0 * params.rho)
    c2 = -1.5 * gamma - (params.K1 / 4.0 + 3.0 * params.rho * v * v / 8.0) / math.sqrt(
        params.EI * params.rho
    )
    return SmallTimeAsymptote(B, c2)


# -- exponential window method ----------------------------------------------------------------
def green_function_ewm(
    params: TrackParams, v: float, t_max: float, n: int, eta_T: float = DEFAULT_ETA_T
) -> tuple[np.ndarray, np.ndarray]:
    """h(t) [m/(N.s)] on t_j = j t_max/(n-1), j = 0..n-1, by inverse FFT with a window.

    Exponential window method (Kausel & Roësset 1992): alpha is sampled on the line
    Omega_j - i eta (inside the causal half plane, where alpha is analytic and, for any
    c >= 0, free of real-axis roots), the inverse FFT gives h(t) e^{-eta t} and e^{eta t}
    is multiplied back.  The FFT period is 2 t_max and eta = eta_T / t_max (T = t_max, the
    returned window): the periodic images h(t + 2m t_max) enter damped by e^{-2 m eta_T},
    while errors are amplified at most by e^{eta_T} at t_max.  eta_T = 8 balances the two
    at about 1e-7 even for an undamped track (c = 0), whose h decays only dispersively.

    The sqrt(t) start of h (alpha ~ Omega^{-3/2}) makes a plain FFT converge slowly in
    dt; the two-term asymptote of :func:`small_time_asymptote`, regularised as
    B sqrt(t) e^{-s0 t} (1 + b t) with s0 = sqrt(K0/rho), is subtracted in the frequency
    domain and added back exactly, leaving a residual spectrum ~ Omega^{-7/2}.
    """
    v = check_speed(params, v)
    if not (math.isfinite(t_max) and t_max > 0):
        raise ValueError(f"`t_max` must be > 0 s, got {t_max!r}")
    if int(n) != n or n < 3:
        raise ValueError(f"`n` must be an integer >= 3, got {n!r}")
    if not (math.isfinite(eta_T) and eta_T > 0):
        raise ValueError(f"`eta_T` must be > 0, got {eta_T!r}")
    n = int(n)
    dt = t_max / (n - 1)
    n_fft = 2 * (n - 1)
    period = n_fft * dt
    eta = eta_T / t_max
    asym = small_time_asymptote(params, v)
    s0 = params.cutoff_frequency
    b = (2.0 / 3.0) * asym.c2 + s0
    Om = 2.0 * math.pi * np.fft.fftfreq(n_fft, d=dt) - 1j * eta
    s = 1j * Om + s0
    tail = asym.B * (math.gamma(1.5) * s**-1.5 + b * math.gamma(2.5) * s**-2.5)
    residual = alpha_array(params, v, Om) - tail
    # (1/2pi) sum residual dOmega e^{i Omega t}, dOmega = 2pi/period
    h_win = np.fft.ifft(residual).real * (n_fft / period)
    t = np.arange(n) * dt
    h = h_win[:n] * np.exp(eta * t) + asym.B * np.sqrt(t) * np.exp(-s0 * t) * (1.0 + b * t)
    return t, h


def step_response_ewm(
    params: TrackParams, v: float, t_max: float, n: int, eta_T: float = DEFAULT_ETA_T
) -> tuple[np.ndarray, np.ndarray]:
    """s(t) = int_0^t h [m/N] on the grid of :func:`green_function_ewm`: the deflection under
    a unit load applied suddenly at t = 0 (start from rest); s -> alpha(0; v) as t -> inf.

    The regularised asymptote B sqrt(t) e^{-s0 t} (1 + b t) is integrated exactly
    (incomplete gamma functions) and the smooth remainder by the trapezoidal rule with its
    end correction -dt^2/12 (dh/dt), leaving an O(dt^4) error.
    """
    t, h = green_function_ewm(params, v, t_max, n, eta_T)
    asym = small_time_asymptote(params, v)
    s0 = params.cutoff_frequency
    b = (2.0 / 3.0) * asym.c2 + s0
    dt = t[1] - t[0]
    rem = h - asym.B * np.sqrt(t) * np.exp(-s0 * t) * (1.0 + b * t)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (rem[1:] + rem[:-1]) * dt)))
    s -= dt * dt / 12.0 * np.gradient(rem, dt, edge_order=2)  # rem'(0) = 0 (rem ~ t^{5/2})
    s[0] = 0.0
    s += asym.B * (
        math.gamma(1.5) * gammainc(1.5, s0 * t) / s0**1.5
        + b * math.gamma(2.5) * gammainc(2.5, s0 * t) / s0**2.5
    )
    return t, s


# -- time-domain modal superposition --------------------------------------------------------
#: Gauss–Legendre points per panel and the phase [rad] a panel may span (resolves the
#: oscillation of sin(omega_d t) cos(k v t) in k to ~1e-8 relative).
_GL_ORDER = 12
_PHASE_PER_PANEL = 0.75
#: Truncation wavenumber K = max(_K_BETA beta, _K_TIME / sqrt(a t)), a = sqrt(EI/rho); the
#: tail beyond K is added by two integrations by parts (error ~ 1/(a^3 K^5 t^2)).
_K_BETA = 8.0
_K_TIME = 14.0


def _modal_h(params: TrackParams, v: float, t: float, xg: np.ndarray, wg: np.ndarray) -> float:
    """h(t) for one t > 0: (1/pi rho) e^{-gamma t} int_0^inf sin(wd t) cos(k v t)/wd dk."""
    rho, EI, K1, K0 = params.rho, params.EI, params.K1, params.K0
    gamma = params.c / (2.0 * rho)
    beta = foundation_wavenumber(params)
    a = math.sqrt(EI / rho)

    def wd(k):  # damped modal frequency [rad/s]; imaginary if a mode is overdamped
        return np.sqrt(((EI * k**4 + K1 * k**2 + K0) / rho - gamma**2) + 0j)

    K = max(_K_BETA * beta, _K_TIME / math.sqrt(a * t))
    phase = (abs(wd(K)) + K * v) * t
    edges = np.unique(
        np.concatenate(
            (K * np.sqrt(np.linspace(0.0, 1.0, int(phase / _PHASE_PER_PANEL) + 2)),
             np.linspace(0.0, K, int(8.0 * K / beta) + 2))
        )
    )
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
    k = (mid[:, None] + half[:, None] * xg).ravel()
    w = (half[:, None] * wg).ravel()
    wk = wd(k)
    total = float(np.dot(w, (np.sin(wk * t) / wk).real * np.cos(k * v * t)))
    # tail: int_K^inf (1/2)[sin(phi+) + sin(phi-)]/wd, phi± = (wd ± k v) t, by parts twice
    wK = wd(K).real
    dQ, d2Q = 4 * EI * K**3 + 2 * K1 * K, 12 * EI * K**2 + 2 * K1
    dw = dQ / (2 * rho * wK)
    d2w = (d2Q / (2 * rho) - dw**2) / wK
    for sgn in (1.0, -1.0):
        phi, dphi = (wK + sgn * K * v) * t, (dw + sgn * v) * t
        g = 1.0 / (wK * dphi)  # amplitude / phase derivative
        dg = -(dw * (dw + sgn * v) + wK * d2w) * t * g * g
        total += 0.5 * (math.cos(phi) * g - math.sin(phi) * dg / dphi)
    return math.exp(-gamma * t) * total / (math.pi * rho)


def green_function_modal(params: TrackParams, v: float, t: np.ndarray | float) -> np.ndarray:
    """h(t) [m/(N.s)] by superposition of wavenumber modes (independent of alpha).

    Fourier-transforming Eq. 1 in x, mode k obeys rho q'' + c q' + (EI k^4 + K1 k^2 + K0) q
    = delta(t) for a unit impulse at x = 0, t = 0, so g_k(t) = e^{-gamma t} sin(wd t)/(rho wd)
    (gamma = c/2rho, wd^2 = (EI k^4 + K1 k^2 + K0)/rho - gamma^2) and the deflection at the
    load position x = v t is h(t) = (1/2pi) int g_k(t) e^{i k v t} dk = (1/2pi) int cos(k v t)
    g_k(t) dk (g_k even in k).  Composite Gauss–Legendre in k with panels following the
    phase, plus an integration-by-parts tail.  h = 0 for t <= 0.  Cost grows ~ t.
    """
    v = check_speed(params, v)
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    xg, wg = roots_legendre(_GL_ORDER)
    out = np.array([_modal_h(params, v, ti, xg, wg) if ti > 0 else 0.0 for ti in tt.ravel()])
    return out.reshape(tt.shape) if np.ndim(t) else out.reshape(())
