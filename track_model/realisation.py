"""O(1)-per-step realisation of the rail's moving-load Green's function (dynamic Eq. 5).

alpha(Omega; v) (closed form, :func:`track_model.green.alpha_array`) is fitted by the
pole–residue model of :mod:`track_model.pole_residue` (relaxed vector fitting, Gustavsen &
Semlyen 1999; Gustavsen 2006),

    alpha(Omega) ~ sum_j r_j / (i Omega - p_j),   h(t) ~ sum_j r_j e^{p_j t},   Re p_j < 0,

with two exact linear constraints on the residues: sum r_j = 0 (h(0) = 0: no instantaneous
compliance) and sum -r_j/p_j = alpha(0; v) (the quasi-static limit, Eq. 5–6).  Each pole is
a first-order mode x' = p x + P(t); with P linear over a step (first-order hold) the modes
are advanced exactly (exponential integrator, phi-functions), so w0 = sum Re(m r x) costs
O(n_poles) per step with no history.  :func:`attach_mass` closes the loop with a wheel
rigidly on the rail (Eq. 7); :func:`measure_accuracy` reports the errors (docs/dynamic-track.md).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .green import (
    alpha_array,
    green_function_ewm,
    radiation_threshold,
    small_time_asymptote,
    step_response_ewm,
)
from .params import TrackParams, check_speed
from .pole_residue import (
    PoleResidueFit,
    constrained_residues,
    foh_coefficients,
    frozen,
    relocate_poles,
)
from .receptance import alpha0

#: Default fit tolerance: max |alpha_fit - alpha| over the band, relative to alpha(0; v).
#: 1e-5 keeps w0 errors ~1e-6 of the static deflection, far below the 1e-3 Fig. 5 needs.
DEFAULT_TOL = 1e-5
_VF_ITERATIONS = 10  # pole relocation passes; the error stops improving after ~6
_MAX_PAIRS = 40  # upper limit of the adaptive pole count
_P_MAX = 3.0  # poles are kept within |p| <= _P_MAX * omega_max


@dataclass(frozen=True, eq=False)
class ReceptanceFit(PoleResidueFit):
    """The fit of alpha(Omega; v) under the load (:func:`fit_receptance`) [m/N].

    alpha0     alpha(0; v) [m/N], reproduced exactly
    omega_max  upper end of the fitted band [rad/s]
    alpha_error  max |alpha_fit - alpha| / alpha0 on a check grid over [0, omega_max]
    """

    alpha0: float
    omega_max: float
    alpha_error: float


def _band(params: TrackParams, v: float, tol: float, a0: float) -> tuple[float, np.ndarray]:
    """omega_max and the fitting frequencies [rad/s]: beyond omega_max |alpha| < tol alpha0.
    Log-spaced over the band, linear up to 4 sqrt(K0/rho), clustered at the threshold."""
    wc = params.cutoff_frequency
    A = small_time_asymptote(params, v).A
    omega_max = max(20.0 * wc, (A / (tol * a0)) ** (2.0 / 3.0))
    om_c = radiation_threshold(params, v)
    offsets = np.geomspace(params.c / (8.0 * params.rho), max(om_c, wc / 10.0), 60)
    Om = np.concatenate(
        ([0.0], np.geomspace(1e-2 * wc, omega_max, 300), np.linspace(0.0, 4.0 * wc, 301)[1:],
         om_c + offsets, np.clip(om_c - offsets, 0.0, None))
    )
    return omega_max, np.unique(Om)


def _vector_fit(
    s: np.ndarray, f: np.ndarray, n_pairs: int, omega_lo: float, omega_hi: float, a0: float
) -> tuple[np.ndarray, np.ndarray]:
    im = np.geomspace(omega_lo, omega_hi, n_pairs)
    poles = -im / 50.0 + 1j * im  # standard VF start: lightly damped, log-spaced
    for _ in range(_VF_ITERATIONS):
        poles = relocate_poles(s, f, poles, _P_MAX * omega_hi)
    return poles, constrained_residues(s, f, poles, a0)


@functools.lru_cache(maxsize=32)
def fit_receptance(params: TrackParams, v: float, tol: float = DEFAULT_TOL) -> ReceptanceFit:
    """Stable rational fit of alpha(Omega; v) with max error <= tol * alpha0 (adaptive order).

    Raises ``ValueError`` for c = 0 (an undamped track radiates at real frequencies above
    cut-off; alpha is not a finite sum of stable poles) or if tol is not reached.
    """
    v = check_speed(params, v)
    if params.c <= 0:
        raise ValueError("`c` must be > 0 N.s/m^2 for the dynamic realisation, got 0")
    if not (0 < tol < 0.1):
        raise ValueError(f"`tol` must be in (0, 0.1) (relative to alpha0), got {tol!r}")
    a0 = alpha0(params, v)
    omega_max, Om = _band(params, v, tol, a0)
    f = alpha_array(params, v, Om)
    mid = np.sqrt(Om[1:-1] * Om[2:])  # check grid: geometric midpoints
    f_mid = alpha_array(params, v, mid)
    s = 1j * Om
    start = max(6, int(round(2.0 * math.log10(1.0 / tol))))  # ~2 pole pairs per decade of tol
    for n_pairs in range(start, _MAX_PAIRS + 1, 2):
        poles, res = _vector_fit(s, f, n_pairs, Om[1], omega_max, a0)
        mult = np.where(poles.imag > 0, 2.0, 1.0)
        fit = PoleResidueFit(frozen(poles), frozen(res), frozen(mult))
        err = max(np.abs(fit.receptance(Om) - f).max(), np.abs(fit.receptance(mid) - f_mid).max())
        if err <= tol * a0 and np.all(poles.real < 0):
            return ReceptanceFit(fit.poles, fit.residues, fit.mult, a0, omega_max, float(err / a0))
    raise ValueError(f"vector fit did not reach `tol` = {tol} with {_MAX_PAIRS} pole pairs")


@dataclass(frozen=True, eq=False)
class DynamicResponse:
    """:class:`track_model.component.RailResponse` with the dynamic Green's function.

    State r: float64 array of 2 n_poles numbers (real/imaginary parts of the modal states
    x_j, x_j' = p_j x_j + P), constant in size.  w0 = sum m_j Re(r_j x_j) [m] has no direct
    term in P: h(0) = 0, so the track has no instantaneous compliance.  ``preload=True``
    starts from the steady state under P applied forever (w0 = alpha0 P); otherwise from
    rest (x = 0, w0 = 0: the paper's suddenly applied load).
    """

    fit: ReceptanceFit
    preload: bool = False
    _steps: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_states(self) -> int:
        """Length of the state array r."""
        return 2 * self.fit.poles.size

    def step_coefficients(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(E, G0, G1) with x(t+h) = E x + G0 P_start + G1 P_end (:func:`foh_coefficients`)."""
        return foh_coefficients(self.fit.poles, h, self._steps)

    def initial(self, P: float) -> np.ndarray:
        x = -float(P) / self.fit.poles if self.preload else np.zeros_like(self.fit.poles)
        return x.view(np.float64).copy()

    def deflection(self, r: np.ndarray, P: float) -> float:
        x = r.view(np.complex128)
        return float(np.dot(self.fit.mult, (self.fit.residues * x).real))

    def velocity(self, r: np.ndarray) -> float:
        """dw0/dt [m/s] (no P term: sum r = 0)."""
        x = r.view(np.complex128)
        return float(np.dot(self.fit.mult, (self.fit.residues * self.fit.poles * x).real))

    def acceleration(self, r: np.ndarray, P: float) -> float:
        """d^2w0/dt^2 [m/s^2] for state r and the current force P (exact for the fit)."""
        x = r.view(np.complex128)
        rp = self.fit.residues * self.fit.poles
        return float(np.dot(self.fit.mult, (rp * self.fit.poles * x + rp * float(P)).real))

    def advance(self, r: np.ndarray, P_start: float, P_end: float, h: float) -> np.ndarray:
        E, G0, G1 = self.step_coefficients(h)
        x = E * r.view(np.complex128) + G0 * float(P_start) + G1 * float(P_end)
        return x.view(np.float64)


def dynamic_response(
    params: TrackParams, v: float, *, preload: bool = False, tol: float = DEFAULT_TOL
) -> DynamicResponse:
    """The dynamic rail response at speed v [m/s] for :class:`TrackSetup` (cached fit)."""
    return DynamicResponse(fit_receptance(params, check_speed(params, v), float(tol)), preload)


# -- measured accuracy ------------------------------------------------------------------
@dataclass(frozen=True)
class RealisationAccuracy:
    """Errors of a fit against the exact track (EWM, :mod:`track_model.green`).

    alpha_error  max |alpha_fit - alpha| / alpha0 over the fitted band
    h_error      max |h_fit - h| / max |h| over [0, t_window]
    step_error   max |s_fit - s| / alpha0, s = int h (load applied suddenly), same window
    static_error |alpha_fit(0) - alpha0| / alpha0
    """

    n_poles: int
    omega_max: float
    alpha_error: float
    h_error: float
    step_error: float
    static_error: float
    t_window: float


def measure_accuracy(
    params: TrackParams, v: float, tol: float = DEFAULT_TOL, t_window: float = 0.6, n: int = 6001
) -> RealisationAccuracy:
    """Compare :func:`fit_receptance` with the EWM Green's function on n samples."""
    fit = fit_receptance(params, v, tol)
    t, h = green_function_ewm(params, v, t_window, n)
    _, s = step_response_ewm(params, v, t_window, n)
    a0 = fit.alpha0
    return RealisationAccuracy(
        n_poles=int(fit.mult.sum()),
        omega_max=fit.omega_max,
        alpha_error=fit.alpha_error,
        h_error=float(np.abs(fit.impulse_response(t) - h).max() / np.abs(h).max()),
        step_error=float(np.abs(fit.step_response(t) - s).max() / a0),
        static_error=float(abs(fit.receptance(0.0).real - a0) / a0),
        t_window=t_window,
    )


# -- a rigidly attached wheel mass -------------------------------------------------------
def _real_form(fit: ReceptanceFit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Real (A, b, c) with alpha_fit(s) = c (sI - A)^{-1} b: a pair's state is (Re x, Im x)."""
    n = 2 * int((fit.mult == 2).sum()) + int((fit.mult == 1).sum())
    a_mat, b_vec, c_vec = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    i = 0
    for p, r, m in zip(fit.poles, fit.residues, fit.mult):
        if m == 1:
            a_mat[i, i], b_vec[i], c_vec[i] = p.real, 1.0, r.real
            i += 1
        else:
            a_mat[i : i + 2, i : i + 2] = [[p.real, -p.imag], [p.imag, p.real]]
            b_vec[i], c_vec[i : i + 2] = 1.0, [2.0 * r.real, -2.0 * r.imag]
            i += 2
    return a_mat, b_vec, c_vec


def attach_mass(fit: ReceptanceFit, mass: float) -> ReceptanceFit:
    """Rail with a mass [kg] rigidly attached at the load point (permanent contact, Eq. 7).

    Input: the external force on the wheel P_ext [N] (gravity + suspension); output w0 = w1.
    alpha_c = alpha / (1 - mass Omega^2 alpha), realised exactly from the fitted modes:
    with w0 = c x and sum r = 0, w0'' = c A^2 x + (c A b) P, so P = (P_ext - mass c A^2 x) /
    (1 + mass c A b) closes the loop on x' = A x + b P; the closed-loop matrix is
    diagonalised once.  Use this instead of solving w1 = w0 step by step against the FOH
    track: that inversion has a discrete zero near -1.5 (P_end weighs less than P_start in
    w0 at the step end, as h ~ sqrt(t)) and diverges for any step.  The contact force is
    P = P_ext - mass * (acceleration of w0), see :meth:`DynamicResponse.acceleration`.
    """
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"`mass` must be > 0 kg, got {mass!r}")
    a_mat, b_vec, c_vec = _real_form(fit)
    cab = c_vec @ a_mat @ b_vec
    a_cl = a_mat - mass * np.outer(b_vec, c_vec @ a_mat @ a_mat) / (1.0 + mass * cab)
    lam, vec = np.linalg.eig(a_cl)  # real matrix: exact real values and conjugate pairs
    rc = (c_vec @ vec) * np.linalg.solve(vec, b_vec) / (1.0 + mass * cab)
    if np.any(lam.real >= 0):
        raise ValueError(f"the track fit with `mass` = {mass} kg attached is unstable")
    real, upper = lam.imag == 0, lam.imag > 0
    poles = np.concatenate((lam[real].real.astype(complex), lam[upper]))
    res = np.concatenate((rc[real].real.astype(complex), rc[upper]))
    mult = np.where(poles.imag > 0, 2.0, 1.0)
    return ReceptanceFit(
        frozen(poles), frozen(res), frozen(mult), fit.alpha0, fit.omega_max, fit.alpha_error
    )
