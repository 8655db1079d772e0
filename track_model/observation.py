"""Rail deflection and bending moment at FIXED track positions as the contacts pass (Eq. 1).

Post-processing of the contact forces P_j(t_n) of a run: contact j is at x_j(t) = v t - a_j
(a_j >= 0 behind contact 1).  Independent of the moving-frame realisation
(:mod:`track_model.multi_contact`): Eq. 1 is Fourier-transformed in x, and each wavenumber mode

    rho q_k'' + c q_k' + kappa_k q_k = sum_j P_j(t) e^{-i k x_j(t)},   kappa_k = EI k^4 + K1 k^2 + K0

is split into its two first-order modes y' = mu y + f (mu_+-, roots of rho mu^2 + c mu + kappa_k;
q = (y_+ - y_-)/(rho (mu_+ - mu_-))).  With P_j linear over a step (first-order hold) and the
convected phase e^{-i k v t} exact, a step is exact:

    y(t+h) = e^{mu h} y(t) + h e^{-i k v (t+h)} [(phi1 - phi2)(z) C(P(t)) + phi2(z) C(P(t+h))],
    z = (mu + i k v) h,   C(P) = sum_j P_j e^{i k a_j}.

Wavenumber quadrature: the uniform grid k_n = n 2pi/L, n = 0..N-1, k_{N-1} <= k_max, with the
trapezoidal weights (1/L)(1, 2, 2, ...) on k >= 0 (q_{-k} = conj q_k for real loads) is EXACT for a
ring track of circumference L: the result is the infinite track plus periodic images of the
response at x +- m L.  The steady bowl decays like e^{-0.64 |x|} (Table 1), so its images vanish
for L >= 200 m; waves radiated by load changes come back after travelling L, damped by
e^{-gamma L/c_g} (gamma = c/2rho).  Default L = 2000 m.

Static correction (mode acceleration).  q_k is split as f_k/kappa_k + r_k: the first part is
summed exactly for the infinite beam (the static deflection and moment lines of fixed loads,
residues of :mod:`track_model.offset_receptance` at v = 0), and only the dynamic remainder r_k
goes through the k-quadrature.  For a steadily moving load r_k ~ f_k rho v^2 k^2/kappa_k^2, so
the moment integrand k^2 r_k decays like k^-4 instead of k^-2 and the truncation error of M is
about rho v^2 P/(3 pi EI k_max^3) (2.5e-6 N.m per N at v = 100 m/s, k_max = 25 beta: 6e-6 of
Hetényi's P/4beta); that of w is smaller by ~k_max^2.  A load applied suddenly to the rail at
rest (preload=False) excites every mode with amplitude f/kappa, which M resolves only like
P/(pi k_max) right after the onset; that free vibration decays like e^{-gamma t}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .offset_receptance import check_trailing, dispersion_roots_array
from .params import TrackParams, check_positive, check_speed
from .pole_residue import phi12
from .receptance import foundation_wavenumber


@dataclass(frozen=True)
class RingGrid:
    """Wavenumber grid: ring circumference ``length`` [m] (spacing 2pi/L) and the truncation
    wavenumber k_max = ``k_max_beta`` * beta [1/m], beta = (K0/4EI)^(1/4)."""

    length: float = 2000.0
    k_max_beta: float = 25.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", check_positive("length", self.length, "m"))
        object.__setattr__(self, "k_max_beta", check_positive("k_max_beta", self.k_max_beta, "(1)"))

    def wavenumbers(self, params: TrackParams) -> np.ndarray:
        """k_n = n 2pi/L [1/m], n = 0..N-1."""
        dk = 2.0 * math.pi / self.length
        return dk * np.arange(int(self.k_max_beta * foundation_wavenumber(params) / dk) + 1)


@dataclass(frozen=True, eq=False)
class ObservationResult:
    """t [s] (n_t,), x_obs [m] (n_obs,), w [m] and M [N.m] (n_t, n_obs); w positive
    downward, M = -EI w'' (sagging positive)."""

    t: np.ndarray
    x_obs: np.ndarray
    w: np.ndarray
    M: np.ndarray


def _check_inputs(t, P, x_obs, n_c: int):
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError(f"`t` must be finite, strictly increasing times in s, got {t!r}")
    P = np.asarray(P, dtype=float)
    if P.ndim == 1 and n_c == 1:
        P = P[:, None]
    if P.shape != (t.size, n_c) or not np.all(np.isfinite(P)):
        raise ValueError(f"`P` must be finite forces in N of shape ({t.size}, {n_c}), got shape {P.shape}")
    x = np.asarray(x_obs, dtype=float).ravel()
    if x.size < 1 or not np.all(np.isfinite(x)):
        raise ValueError(f"`x_obs` must be finite positions in m, got {x_obs!r}")
    return t, P, x


def _static_kernel(params: TrackParams):
    """Infinite-beam static w and M per unit fixed load at distance d [m] (the f/kappa part):
    i sum_{Im k > 0} (1, EI k^2) e^{i k |d|}/D'(k), D = EI k^4 + K1 k^2 + K0 (even in k; the
    residues of :func:`track_model.offset_receptance.deflection_line` at v = 0, roots once)."""
    ku = dispersion_roots_array(params, 0.0, 0.0)[2:]
    amp = 1j / (4.0 * params.EI * ku**3 + 2.0 * params.K1 * ku)

    def kernel(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = np.exp(1j * ku * np.abs(d)[..., None]) * amp
        return e.sum(axis=-1).real, params.EI * (e * ku**2).sum(axis=-1).real

    return kernel


#: How the modes are stepped through a history: ``(ring, t, P, s0, progress)`` -> the dynamic
#: remainder's outputs (n_t, 2 n_obs) (:meth:`ModalRing.outputs`).
Recurrence = Callable[["ModalRing", np.ndarray, np.ndarray, np.ndarray, "Callable[[int], None] | None"], np.ndarray]


def observe(
    params: TrackParams, v: float, trailing, t, P, x_obs, *, preload: bool = True,
    grid: RingGrid = RingGrid(), progress: Callable[[int], None] | None = None,
    recurrence: Recurrence | None = None,
) -> ObservationResult:
    """w(x_obs, t_n) [m] and M(x_obs, t_n) [N.m] from contact forces P[n, j] [N] at times t[n]
    [s], contacts at x_j(t) = v t - a_j (``trailing`` = a_j [m]), forces linear between samples.

    preload=True starts from the steady state under P[0] moving forever (the steady bowl);
    False from a rail at rest with P[0] applied suddenly at t[0].  Cost per step O(N (n_c +
    n_obs)), N = k_max L/2pi modes (~5000 by default); ``progress(n)`` is called after every
    block of n steps.  Raises ``ValueError`` if a contact comes farther than L/4 from an
    observation point (its ring image would be closer than 3L/4).  ``recurrence`` steps the
    modes (:data:`Recurrence`); the default is :meth:`ModalRing.outputs`, numpy's loop, and
    wheelrail.io.ring_recurrence has the same loop compiled.

    The modes are stepped in the convected variable u = e^{i k v t} y, whose step has no
    phase (u(t+h) = e^{(mu + i k v) h} u(t) + h [(phi1 - phi2)(z) C(P(t)) + phi2(z) C(P(t+h))],
    the module docstring's step times e^{i k v (t+h)}); the phase e^{-i k v t} enters
    the outputs only, rotated by e^{-i k v h} per step and recomputed exactly every
    PHASE_REFRESH steps (the rotation's rounding stays below PHASE_REFRESH x 1e-16).
    """
    v = check_speed(params, v)
    a = check_trailing(trailing)
    t, P, x = _check_inputs(t, P, x_obs, a.size)
    L = grid.length
    span = np.abs(x[None, :, None] - (v * t[:, None, None] - a[None, None, :])).max()
    if span > L / 4:
        raise ValueError(f"`length` of the ring grid must be >= 4 x {span:.4g} m (the farthest "
                         f"contact-observation distance), got {L!r} m")
    ring = ModalRing(params, v, a, x, grid)
    out = (recurrence or ModalRing.outputs)(ring, t, P, ring.initial(P[0], preload), progress)
    n_obs = x.size
    w_s, M_s = _static_kernel(params)(x[None, :, None] - (v * t[:, None, None] - a[None, None, :]))
    w = out[:, :n_obs] + np.einsum("toj,tj->to", w_s, P)
    M = out[:, n_obs:] + np.einsum("toj,tj->to", M_s, P)
    return ObservationResult(t, x, w, M)


#: The output phase e^{-i k v t_n} is recomputed by exp every this many steps (between, it is
#: rotated by one multiplication per step: rounding grows by ~1e-16 a step, so < 1e-13).
PHASE_REFRESH = 512
#: Steps per block: the block's forces and outputs are each one real matrix product; 64 x N
#: complex (5 MB at N = 5000) per block array.
BLOCK = 64


def _real_rows(W: np.ndarray) -> np.ndarray:
    """(2N, n_rows) real: column r holds (Re W_rk, -Im W_rk) interleaved, so that a complex
    (T, N) array D viewed as float (T, 2N) gives D.view(float) @ this = Re(D W^T)."""
    out = np.empty((W.shape[1], 2, W.shape[0]))
    out[:, 0, :], out[:, 1, :] = W.real.T, -W.imag.T
    return out.reshape(2 * W.shape[1], W.shape[0])


class _ModalSteps:
    """The exact first-order-hold step of the convected modes for a step h [s], by h: the decay
    A = e^{z}, the hold weights h (phi1 - phi2)(z) and h phi2(z) scaled by to_q, z = (mu + i k v) h,
    and the phase rotation e^{-i k v h}; computed once per distinct h."""

    def __init__(self, rate: np.ndarray, to_q: np.ndarray, lam: np.ndarray) -> None:
        self.rate, self.to_q, self.lam = rate, to_q, lam
        self._cache: dict[float, tuple[np.ndarray, ...]] = {}

    def __call__(self, h: float) -> tuple[np.ndarray, ...]:
        hit = self._cache.get(h)
        if hit is None:
            phi1, phi2 = phi12(self.rate * h)
            hit = (np.exp(self.rate * h), h * (phi1 - phi2) * self.to_q, h * phi2 * self.to_q, np.exp(self.lam * h))
            self._cache[h] = hit
        return hit


class ModalRing:
    """The ring's wavenumber modes (module docstring) for contacts trailing by ``a`` [m] and
    gauges at ``x`` [m]: :meth:`initial` is the state (s+, s-) at the first sample, :meth:`outputs`
    steps it through a force history.  What a step needs: ``steps(h)`` (the decay, the hold
    weights, the phase rotation), ``Ea`` (N, n_c) (C(P) = Ea @ P), ``lam`` = -i k v, and the
    output rows ``W``, ``W_kappa`` (2 n_obs, N) complex: the outputs at t_n are
    Re(sum_k W_rk e^{lam_k t_n} (s+ - s-)_k) - Re(sum_k W_kappa_rk e^{lam_k t_n} C_k(P_n))."""

    def __init__(self, params: TrackParams, v: float, a: np.ndarray, x: np.ndarray, grid: RingGrid) -> None:
        rho, EI, gamma = params.rho, params.EI, params.c / (2.0 * params.rho)
        k = grid.wavenumbers(params)
        kappa = EI * k**4 + params.K1 * k**2 + params.K0
        root = np.sqrt(gamma**2 - kappa / rho + 0j)
        mu = np.stack((-gamma + root, -gamma - root))  # (2, N)
        if np.any(np.abs(mu[0] - mu[1]) < 1e-10 * np.abs(mu[0])):
            raise ValueError("a wavenumber mode is critically damped; change `length` slightly")
        self.to_q = 1.0 / (rho * (mu[0] - mu[1]))
        self.mu, self.lam = mu, -1j * k * v
        self.Ea = np.exp(1j * np.outer(k, a))  # C(P) = Ea @ P
        # (n_c, 2N) real, (Re, Im) interleaved: P @ this, viewed as complex, is C(P) without a copy
        self.Ea_ri = np.ascontiguousarray(self.Ea.T).view(float)
        wts = np.full(k.size, 2.0 / grid.length)
        wts[0] = 1.0 / grid.length
        Wx = wts * np.exp(1j * np.outer(x, k))  # (n_obs, N)
        self.W = np.concatenate((Wx, EI * Wx * k**2))  # w rows, then M rows
        self.W_kappa = self.W / kappa
        # Re(sum_k D_k W_k) as one real product: D viewed as (re, im) pairs against (Re W, -Im W)
        self.W_ri, self.W_kappa_ri = _real_rows(self.W), _real_rows(self.W_kappa)
        self.steps = _ModalSteps(mu - self.lam, self.to_q, self.lam)

    def initial(self, P0: np.ndarray, preload: bool) -> np.ndarray:
        """(s+, s-) (2, N) at the first sample: the steady state under P0 moving forever
        (``preload``), else a rail at rest."""
        if not preload:
            return np.zeros((2, self.lam.size), dtype=complex)
        return (self.Ea @ P0 / (self.lam - self.mu)) * self.to_q

    def outputs(self, t: np.ndarray, P: np.ndarray, s0: np.ndarray,
                progress: Callable[[int], None] | None) -> np.ndarray:
        """The dynamic remainder's (w rows, M rows) at every t[n]: (n_t, 2 n_obs), from the state
        ``s0`` at t[0] (numpy: a block's forces and outputs are each one real matrix product)."""
        lam, s = self.lam, s0.copy()
        out = np.empty((t.size, self.W_ri.shape[1]))
        phase = np.exp(lam * t[0])
        C_prev = None
        for b0 in range(0, t.size, BLOCK):
            b1 = min(b0 + BLOCK, t.size)
            C = (P[b0:b1] @ self.Ea_ri).view(complex)  # C(P_n) of the block's points
            D = np.empty_like(C)  # (s+ - s-) at each point of the block
            Phi = np.empty_like(C)  # e^{-i k v t_n}
            for i, n in enumerate(range(b0, b1)):
                if n > 0:
                    s, phase = self._step(s, phase, C_prev, C[i], t, n)
                np.subtract(s[0], s[1], out=D[i])
                Phi[i] = phase
                C_prev = C[i]
            D *= Phi
            Phi *= C  # C_prev (a row of C) is still needed
            out[b0:b1] = D.view(float) @ self.W_ri - Phi.view(float) @ self.W_kappa_ri
            if progress is not None:
                progress(b1 - b0 - (b0 == 0))
        return out

    def _step(self, s: np.ndarray, phase: np.ndarray, C0: np.ndarray, C1: np.ndarray, t: np.ndarray,
              n: int) -> tuple[np.ndarray, np.ndarray]:
        """s and the phase from t[n-1] to t[n], forces C0 -> C1 (s updated in place)."""
        A, G0, G1, rotate = self.steps(float(t[n] - t[n - 1]))
        s *= A
        s += G0 * C0
        s += G1 * C1
        return s, (np.exp(self.lam * t[n]) if n % PHASE_REFRESH == 0 else phase * rotate)
