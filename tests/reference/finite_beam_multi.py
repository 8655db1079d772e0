"""Independent monolithic reference: several moving oscillators on a long finite beam.

Written for checking the package's several-contact co-simulation ("the dynamic two-wheel case
against an independent long finite beam with two moving oscillators, within 0.01 in w0_i_bar and
P_i/P0").  Nothing of the package's physics is imported: only
:class:`track_model.params.TrackParams` for the parameter values, and the dense linear solve
:func:`vehicle_model.dense_solve.solve_small` (no physics: Gaussian elimination).  It follows
wheelrail/report/finite_beam.py (one oscillator) in method but shares no code with it.

Problem (SI units; deflections positive downward; contact forces positive in compression)
------------------------------------------------------------------------------------------
Rail (paper Eq. 1, Table 1): ``EI w'''' - K1 w'' + K0 w + c w_t + rho w_tt = sum_i P_i(t)
delta(x - x_i(t))``, K1 = G_P H_P, contact i at x_i(t) = x_s + v t - a_i (a_1 = 0 leads).
Vehicle: ``M q'' + C q' + K q = G - sum_i e_{w_i} P_i`` (:class:`MovingVehicle`; the caller
chooses the gravity convention in G).  Contact (Eq. 16-17): xi_i = q_{w_i} - w0_i - z_i with
z_i(t) = z(v t - a_i) the irregularity at the wheel's own along-track position, and
P_i = C_H xi_i^1.5 for xi_i > 0 else 0 (loss of contact); or bilateral linear P_i = k_c xi_i;
or permanent xi_i = 0.  Start from rest with zero deflections, the loads applied suddenly at
t = 0 (the paper's start), or from the moving steady state (``initial="static"``).

Method
------
*Long finite beam, sine modes.*  Simply supported beam of length L, w = sum_n Q_n sin(k_n x),
k_n = n pi / L::

    rho Q_n'' + c Q_n' + s_n Q_n = (2/L) sum_i sin(k_n x_i(t)) P_i(t),
    s_n = EI k_n^4 + K1 k_n^2 + K0.

All modes decay at the same rate c/(2 rho) = 13 1/s (Table 1).

*Beam length: why the ends do not matter.*  The trajectories [x_s - max a_i, x_s + v t_end] are
centred with d = C_G_END t_end / 2 = 510 m (t_end = 0.6 s) to either end
(:func:`default_length`): a wave reflected at an end is back at a contact by t_end only if its
group velocity c_g = (2 EI k^3 + K1 k)/(rho omega) exceeds 2 d / t_end = 1700 m/s, i.e.
k >= 2.6 rad/m, omega >= 2 500 rad/s (400 Hz; Table 1), and then it has travelled for
tau >= 2 d / c_g and is attenuated by e^{-13 tau}.  The finite_beam.py rule (d = 220 m,
threshold 733 m/s) is too short here: the Hertz contacts respond at high frequency — a sudden
start and each end of the corrugation ring a rail mode trapped between the two wheels (789 Hz for a = 2.5 m, close to
the k = 3 pi / a standing wave and to the single-contact Hertz-rail resonance ~784 Hz), with
~1e-2 P0 and c_g ~ 2.5 km/s — and with L halved (d = 240 m) the reflections move P/P0 by
3.3e-4.  With
d = 510 m the fastest strongly excited waves need tau >= 0.4 s (e^{-5.2} = 5.5e-3 of an
already small amplitude).  Measured (corrugated two-chain case): doubling L (modes scaled)
changes P/P0 by 2.2e-5 and w0/w_static by 3e-7.

*Modes and the residual flexibility.*  Modes up to k_max = 4 pi rad/m (0.5 m wavelength,
N = 4 L / m, :func:`default_n_modes`) are integrated; the truncated ones have
omega_n >= 5.2e4 rad/s, ten times the highest significant response (the ~5 000 rad/s above;
the corrugation gives 628 rad/s and k v <= 1 260 rad/s), so they respond quasi-statically and
enter as a massless flexibility in series at the contacts, including the cross terms
(:func:`residual_flexibility_matrix`)::

    R_ij = (2/L) sum_{n>N} sin(k_n x_i) sin(k_n x_j) / s_n
         ~ (1/pi) int_{k_N + pi/2L}^inf cos(k (a_i - a_j)) dk / s(k)      (constant in time),

the dropped image term cos(k_n (x_i + x_j)) alternating in n (~4e-4 R_ii; checked against the
direct sum).  R_ii = 8.3e-12 m/N = 1.6e-4 alpha0; R_12 is 1.1e-2 R_11 at a = 2.5 m (k_N a is
close to 10 pi) but 0.05 R_11 at a = 1.8 or 2.3 m and 0.26 R_11 at 0.7 m, so they are kept.
Measured: 1.5 N and 2 N change P/P0 by 1.7e-5 and 2.3e-5; k_max = 2 pi would be 1.3e-3 off
(the trapped mode at k ~ 3.8 rad/m is then too close to the cut).

*Time stepping.*  The trapezoidal rule on the modal states (Q_n, Q_n') and Newmark's average
acceleration (the same rule) on the vehicle: second order, unconditionally stable, the whole
coupled system is one trapezoidal scheme.  The step matrix of the modes is diagonal and the
n contact loads couple them only through the rank-n terms Phi^T P and Phi Q (Phi = sin(k_n
x_i(t_{j+1})), n x N).  Eliminating the modes (Woodbury: diagonal plus rank n) gives the rail
deflection under the contacts as w0 = a + B P with B = Phi diag(e_n) Phi^T + R (e_n the
diagonal step flexibility); the vehicle likewise gives q_w = u + H_v P.  Each step thus solves
the n-dimensional contact problem xi = s - (H_v + B) P(xi) and back-substitutes; a step costs
O(N n^2) (the sines are advanced by a complex rotation, resynchronised every RESYNC steps).

*Contact solve.*  Hertz: Newton on G(xi) = xi + A f(xi) - s, f = C_H xi_+^1.5, with Armijo
backtracking on |G|^2 (:func:`_solve_contact`).  f is C^1, so no active set or semismooth
machinery is needed for the loss of contact (a lost contact simply has f = f' = 0); J = I + A
diag(f') is nonsingular for symmetric positive definite A, which makes the damped Newton
globally convergent.  It stops at |G| <= 1e-13 max|s|, i.e. each P_i to ~1e-12 relative;
the tests recompute P - C_H xi_+^1.5 from the outputs (<= 1e-10 P0).  About 2 iterations a step.

*Initial states.*  "rest": zero modal and vehicle states, P(0) from the contact law at
xi = -z(0) with A = R, the vehicle accelerations from M q'' = G - E P.  "static": the moving
steady state, modal particular solution Q_n = Im[(2/L) sum_j P_j e^{i k_n (x_j + v t)} /
(s_n - rho k_n^2 v^2 + i c k_n v)] with the vehicle's static equilibrium K q = G - E P solved
together with the contact law (Newton for Hertz).

Accuracy and cost (two chains, a = 2.5 m, Hertz, corrugation, from rest, 0.6 s)
--------------------------------------------------------------------------------
Max change under halving dt (P/P0 ; w0/w_static): 5e-5 -> 2.5e-5 s 6.3e-3 ; 8.1e-5,
2.5e-5 -> 1.25e-5 s 1.66e-3 ; 2.1e-5, 1.25e-5 -> 6.25e-6 s 4.3e-4 ; 5.5e-6, 6.25e-6 ->
3.125e-6 s 1.1e-4 ; 1.4e-6 (ratios 3.8, 3.9, 4.0).  Error against Richardson of the two finest:
dt = 2.5e-5 s 2.2e-3 ; 2.8e-5, dt = 1.25e-5 s 5.7e-4 ; 7.3e-6, :func:`richardson` of
(2.5e-5, 1.25e-5 s) 2.0e-4 ; 2.5e-6.  The time-step error is the phase drift of the 789 Hz
trapped mode (omega h = 0.06 at 1.25e-5 s).  **Use dt = 1.25e-5 s** (total error ~6e-4 in
P/P0 and ~1e-5 in w0/w_static with the space errors above) or Richardson of dt = 1.25e-5 and
6.25e-6 s (~4e-5).  Cost: L = 1 082.5 m, N = 4 330 modes, ~110 us per step on one core:
2.6 s at 2.5e-5 s, 5 s at 1.25e-5 s.

Converged values: max P/P0 = 1.3525 (leader, t = 0.0737 s) and 1.3817 (trailer, 0.0711 s),
max w0/w_static = 1.9065 and 1.9398 (w_static = P0 alpha(0; v, 0), P0 = 98.1 kN per chain;
both maxima in the start transient, the neighbour adding alpha(-+a)/alpha(0) = 0.362 / 0.371).
Contact is never lost: min P/P0 after the start 0.824 / 0.835; in the corrugation
(t = 0.2-0.45 s) P/P0 stays in [0.900, 1.163] / [0.879, 1.163] and w0/w_static in
[1.258, 1.524] / [1.279, 1.509].  (The paper reports a loss of contact at t = 0.2 s for
Fig. 8c; neither this reference for one chain, min P/P0 = 0.816, nor the quasi-static
tests/reference/monolithic.py finds one with the corrugation as printed.  A 4 mm corrugation
does lift a single chain off, which the tests use to exercise the loss of contact.)

Two chains 200 m apart differ from single-chain runs by 2.7e-3 in P/P0 (7e-5 in w0/w_static):
fast bending waves (1-2.5 km/s) cross 200 m in ~0.1 s and are attenuated only by e^{-13 tau};
the difference is converged in dt and ten times smaller at 400 m, so it is physical.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from track_model.params import TrackParams
from vehicle_model.dense_solve import solve_small

__all__ = [
    "MovingVehicle",
    "MultiReferenceResult",
    "corrugation",
    "default_length",
    "default_n_modes",
    "multi_oscillator_reference",
    "paper_chain",
    "quasi_static_alpha_offset",
    "residual_flexibility_matrix",
    "richardson",
    "two_chains",
]

#: Threshold group velocity [m/s] of the end-distance rule: the ends are d = C_G_END t_end / 2
#: away from the trajectory, so only waves faster than C_G_END can be back by t_end (module doc).
C_G_END: float = 1700.0
#: Highest wavenumber integrated dynamically by default [rad/m] (0.5 m wavelength, module doc).
K_MAX_DEFAULT: float = 4.0 * math.pi
#: Relative tolerance of the per-step contact solve: |residual| <= CONTACT_RTOL * max|s| [m].
CONTACT_RTOL: float = 1e-13
#: Steps between re-synchronisations of the rotated sin(k_n x_i(t)) with exact sines.
RESYNC: int = 1024


@dataclass(frozen=True)
class MovingVehicle:
    """Linear vehicle M q'' + C q' + K q = G - sum_i e_{w_i} P_i moving at speed v.

    M, C, K : (n_dofs, n_dofs) mass [kg], damping [N s/m], stiffness [N/m] (M invertible).
    G : (n_dofs,) constant external load [N] (gravity as the caller chooses it).
    wheels : 0-based DOF index of each wheel in contact, in contact order.
    trailing : a_i [m] of each wheel behind the leading one (a_1 = 0, a_i >= 0).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    wheels: tuple[int, ...]
    trailing: tuple[float, ...]

    def __post_init__(self) -> None:
        n = np.asarray(self.G).shape[0] if np.ndim(self.G) == 1 else -1
        if n < 1:
            raise ValueError(f"`G` must be a 1-D array of n_dofs loads [N], got shape {np.shape(self.G)}")
        for name in ("M", "C", "K"):
            if np.shape(getattr(self, name)) != (n, n):
                raise ValueError(f"`{name}` must be ({n}, {n}), got {np.shape(getattr(self, name))}")
        if len(self.wheels) < 1 or len(self.wheels) != len(self.trailing):
            raise ValueError(f"`wheels` {self.wheels} and `trailing` {self.trailing} [m] "
                             "need equal lengths >= 1")
        if len(set(self.wheels)) != len(self.wheels) or not all(0 <= int(w) < n for w in self.wheels):
            raise ValueError(f"`wheels` must be distinct DOF indices in [0, {n}), got {self.wheels}")
        a = np.asarray(self.trailing, dtype=float)
        if a[0] != 0.0 or not np.all(np.isfinite(a)) or np.any(a < 0.0):
            raise ValueError(f"`trailing` must start with 0 and be finite >= 0 m, got {self.trailing}")
        if np.linalg.cond(np.asarray(self.M, dtype=float)) > 1e12:
            raise ValueError("`M` [kg] must be invertible (the start needs the initial accelerations)")


@dataclass(frozen=True)
class MultiReferenceResult:
    """Time histories on t_j = j h: contact forces P [N] (n_contacts, n_t), rail deflection
    under each contact w0 [m] (irregularity not included), vehicle DOFs q [m] (n_dofs, n_t)."""

    t: np.ndarray
    P: np.ndarray
    w0: np.ndarray
    q: np.ndarray


# --------------------------------------------------------------------------------------
# Track: constants, steady receptance by quadrature, residual flexibility
# --------------------------------------------------------------------------------------
def _track(params: TrackParams) -> tuple[float, float, float, float, float]:
    """(EI [N m^2], K1 [N], K0 [N/m^2], c [N s/m^2], rho [kg/m]) from the raw Table 1 fields."""
    return (float(params.E) * float(params.I), float(params.G_P) * float(params.H_P),
            float(params.K0), float(params.c), float(params.rho))


def _check_speed(params: TrackParams, v: float) -> float:
    EI, K1, K0, _, rho = _track(params)
    v_cr = math.sqrt((K1 + 2.0 * math.sqrt(EI * K0)) / rho)
    v = float(v)
    if not (math.isfinite(v) and 0.0 <= v < v_cr):
        raise ValueError(f"`v` must be >= 0 and < v_cr = {v_cr:.6g} m/s, got {v!r}")
    return v


def quasi_static_alpha_offset(params: TrackParams, v: float, xi: float) -> float:
    """Steady deflection [m/N] at moving-frame offset ``xi`` [m] from a unit constant load at v.

    alpha(0; v, xi) = (1/2pi) int e^{ik xi} dk / D(k), D = EI k^4 + (K1 - rho v^2) k^2 - i c v k
    + K0 (load moving towards +x, xi > 0 ahead of it).  D(-k) = conj D(k), so
    alpha = (1/pi) int_0^inf (A cos(k xi) - c v k sin(k xi)) / (A^2 + (c v k)^2) dk, A = Re D,
    by QUADPACK: adaptive (QAG at xi = 0, QAWO Fourier rules otherwise) on pieces split at
    0.5, 1, 2, 5, 20 beta (beta = (K0/(4 EI))^(1/4), the peak of 1/|D|), the tail by QAG / QAWF.
    """
    v = _check_speed(params, v)
    EI, K1, K0, c, rho = _track(params)
    b2, cv, xi = K1 - rho * v * v, c * v, float(xi)

    def mag2(k: float) -> tuple[float, float]:
        A = (EI * k * k + b2) * k * k + K0
        return A, A * A + (cv * k) ** 2

    def re_part(k: float) -> float:  # scaled by K0 so that the integrands are O(1)
        A, m2 = mag2(k)
        return K0 * A / m2

    def im_part(k: float) -> float:
        _, m2 = mag2(k)
        return K0 * cv * k / m2

    beta = (K0 / (4.0 * EI)) ** 0.25
    edges = [0.0, 0.5 * beta, beta, 2.0 * beta, 5.0 * beta, 20.0 * beta]
    d = abs(xi)
    if d == 0.0:
        parts = [(re_part, None, 1.0)]
    else:  # QUADPACK's Fourier rules: QAWO on the pieces, QAWF on the tail
        parts = [(re_part, "cos", 1.0), (im_part, "sin", -math.copysign(1.0, xi))]
    val = 0.0
    for fun, weight, sign in parts:
        kw = dict(weight=weight, wvar=d) if weight else {}
        for lo, hi in zip(edges[:-1], edges[1:]):
            val += sign * integrate.quad(fun, lo, hi, epsabs=1e-14, epsrel=1e-12, limit=400, **kw)[0]
        if weight:
            val += sign * integrate.quad(fun, edges[-1], np.inf, epsabs=1e-15, limlst=200, **kw)[0]
        else:
            val += integrate.quad(fun, edges[-1], np.inf, epsabs=0.0, epsrel=1e-13, limit=400)[0]
    return val / (math.pi * K0)


def default_n_modes(length: float, k_max: float = K_MAX_DEFAULT) -> int:
    """Number of sine modes k_n = n pi / L up to ``k_max`` [rad/m] on a beam of ``length`` [m]."""
    return int(math.ceil(k_max * length / math.pi - 1e-9))


def default_length(v: float, t_end: float, trailing: tuple[float, ...]) -> float:
    """Beam length [m]: the contact trajectories (span v t_end + max a_i) plus d = C_G_END t_end / 2
    on either side (only waves with group velocity >= C_G_END can come back by t_end)."""
    return v * t_end + max(trailing) + C_G_END * t_end


def residual_flexibility_matrix(params: TrackParams, length: float, n_modes: int,
                                offsets: np.ndarray) -> np.ndarray:
    """Static flexibility R_ij [m/N] of the truncated modes n > n_modes between contacts i and j.

    R_ij = (2/L) sum_{n>N} sin(k_n x_i) sin(k_n x_j) / s_n, s_n = EI k_n^4 + K1 k_n^2 + K0.
    sin a sin b = (cos(k(x_i - x_j)) - cos(k(x_i + x_j)))/2; the second (image) term alternates
    with n for contacts near mid-span and is dropped; the first, on the uniform grid (spacing
    pi/L) is the midpoint integral (1/pi) int_{k_N + pi/2L}^inf cos(k d_ij) dk / s(k), constant
    in time because d_ij = a_j - a_i is.  ``offsets`` are the a_i [m].
    """
    EI, K1, K0, _, _ = _track(params)
    k_lo = (n_modes + 0.5) * math.pi / length
    scale = EI * k_lo**4  # integrand scaled to O(1)

    def f(k: float) -> float:
        return scale / ((EI * k * k + K1) * k * k + K0)

    a = np.asarray(offsets, dtype=float)
    n = a.size
    diag = integrate.quad(f, k_lo, np.inf, epsabs=0.0, epsrel=1e-13)[0]
    R = np.full((n, n), diag)
    for i in range(n):
        for j in range(i + 1, n):
            d = abs(a[i] - a[j])
            if d > 0.0:  # QAWF (Fourier integral on [k_lo, inf)), absolute tolerance 1e-11 R_ii
                R[i, j] = R[j, i] = integrate.quad(f, k_lo, np.inf, weight="cos", wvar=d,
                                                   epsabs=1e-11 * diag, limlst=200)[0]
    return R / (math.pi * scale)


# --------------------------------------------------------------------------------------
# Vehicles and irregularity
# --------------------------------------------------------------------------------------
def paper_chain(m=(1125.0, 2000.0, 6875.0), k=(6.3e6, 390e3), c=(23e3, 20e3), g=9.81,
                gravity="wheel") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K, G) of the paper's free chain (Fig. 6, Table 1), wheel = DOF 0.

    Springs k_i and dashpots c_i [N/m, N s/m] join masses i and i+1 [kg].  ``gravity``:
    "wheel" puts P0 = sum(m) g on the wheel (paper Eq. 8), "each" gives G_i = m_i g.
    """
    m = np.asarray(m, dtype=float)
    n = m.size
    k = np.asarray(k, dtype=float).reshape(-1)
    c = np.asarray(c, dtype=float).reshape(-1)
    if k.size != n - 1 or c.size != n - 1:
        raise ValueError(f"need {n - 1} springs `k` and dashpots `c`, got {k.size} and {c.size}")
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i in range(n - 1):
        idx = np.ix_([i, i + 1], [i, i + 1])
        K[idx] += k[i] * np.array([[1.0, -1.0], [-1.0, 1.0]])
        C[idx] += c[i] * np.array([[1.0, -1.0], [-1.0, 1.0]])
    if gravity == "wheel":
        G = np.zeros(n)
        G[0] = m.sum() * g
    elif gravity == "each":
        G = m * g
    else:
        raise ValueError(f'`gravity` must be "wheel" or "each", got {gravity!r}')
    return np.diag(m), C, K, G


def two_chains(a: float = 2.5, **chain_kwargs) -> MovingVehicle:
    """Two independent copies of :func:`paper_chain` (block diagonal), wheels 0 and n, a [m] apart."""
    M, C, K, G = paper_chain(**chain_kwargs)
    n = G.size
    z = np.zeros((n, n))
    def blk(A):
        return np.block([[A, z], [z, A]])

    return MovingVehicle(blk(M), blk(C), blk(K), np.concatenate((G, G)), (0, n), (0.0, float(a)))


def corrugation(e=0.35e-3, x_z1=20.0, x_z2=40.0,
                wavelength=1.0) -> Callable[[np.ndarray], np.ndarray]:
    """Eq. 18 as printed: z(x) = -(e/2)(1 - cos(2 pi x / lambda)) on [x_z1, x_z2], else 0 [m].

    x [m] is the along-track position of the wheel (v t - a_i); z is positive downward, so
    z <= 0 raises the rail surface.
    """
    e, x1, x2, lam = float(e), float(x_z1), float(x_z2), float(wavelength)
    if not (lam > 0.0 and x2 >= x1 and math.isfinite(e)):
        raise ValueError(f"bad corrugation e={e} m, x_z1={x1} m, x_z2={x2} m, wavelength={lam} m")

    def z(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.where((x >= x1) & (x <= x2), -0.5 * e * (1.0 - np.cos(2.0 * np.pi * x / lam)), 0.0)

    return z


# --------------------------------------------------------------------------------------
# Contact: P = f(xi), xi = s - A P solved exactly at each step
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Law:
    kind: str  # "hertz" | "linear" | "permanent"
    C_H: float
    k_c: float


def _solve_contact(law: _Law, s: np.ndarray, A: np.ndarray,
                   xi0: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Solve xi = s - A P(xi) for (P [N], xi [m], Newton iterations); A [m/N] is the step's
    compliance matrix (vehicle + rail + residual), s [m] the compression without new loads.

    Permanent (xi = 0) and linear (P = k_c xi) contacts are one linear solve.  Hertz:
    G(xi) = xi + A f(xi) - s = 0 with f(xi) = C_H max(xi, 0)^1.5, which is C^1 (f' = 1.5 C_H
    sqrt(xi+) is continuous, Hoelder-1/2 at xi = 0).  J = I + A diag(f') is nonsingular for A
    symmetric positive definite (A D is similar to D^1/2 A D^1/2 >= 0), so Newton with Armijo
    backtracking on |G|^2 converges globally; a contact with xi <= 0 (loss of contact) simply
    has f = f' = 0, no active set is needed.  Stops when |G|_inf <= CONTACT_RTOL max|s|, i.e. P
    to ~1e-12 relative.  Pure Python on lists: n is a handful, numpy calls would dominate.
    """
    n = s.size
    if law.kind == "permanent":
        return np.linalg.solve(A, s), np.zeros(n), 0
    if law.kind == "linear":
        xi = np.linalg.solve(np.eye(n) + law.k_c * A, s)
        return law.k_c * xi, xi, 0
    C_H = law.C_H
    sl, Al, x = s.tolist(), A.tolist(), xi0.tolist()
    tol = CONTACT_RTOL * max(max(abs(q) for q in sl), 1e-300)
    rng = range(n)

    def resid(x: list) -> tuple[list, list, list, float]:
        r = [math.sqrt(q) if q > 0.0 else 0.0 for q in x]
        f = [C_H * q * q * q for q in r]
        G = [x[i] + sum(Al[i][j] * f[j] for j in rng) - sl[i] for i in rng]
        return G, f, r, sum(g * g for g in G)

    G, f, r, g2 = resid(x)
    for it in range(200):
        if max(abs(g) for g in G) <= tol:
            return np.array(f), np.array(x), it
        J = [[(1.0 if i == j else 0.0) + Al[i][j] * 1.5 * C_H * r[j] for j in rng] for i in rng]
        d = solve_small(J, G)
        lam = 1.0
        while True:
            x_new = [x[i] - lam * d[i] for i in rng]
            G_new, f_new, r_new, g2_new = resid(x_new)
            if g2_new <= (1.0 - 1e-4 * lam) * g2 or lam < 1e-12:
                break
            lam *= 0.5
        x, G, f, r, g2 = x_new, G_new, f_new, r_new, g2_new
    raise RuntimeError(f"contact Newton did not converge: |G| = {math.sqrt(g2):.3e} m > {tol:.3e} m")


# --------------------------------------------------------------------------------------
# The monolithic trapezoidal run
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Beam:
    """Modal data of the simply supported beam and the contact geometry."""

    L: float
    k: np.ndarray  # (N,) k_n = n pi / L [rad/m]
    s: np.ndarray  # (N,) modal stiffness EI k^4 + K1 k^2 + K0 [N/m^2]
    x0: np.ndarray  # (n_c,) contact positions at t = 0 [m]
    R: np.ndarray  # (n_c, n_c) residual flexibility [m/N]


def _steady_modal(beam: _Beam, params: TrackParams, v: float) -> np.ndarray:
    """(n_c, N) complex: steady modal amplitude per unit load of contact j, (2/L) e^{ik x_j}/Den_n.

    rho q'' + c q' + s q = (2/L) P Im e^{i k (x_j + v t)} has the steady solution
    q = Im[(2/L) P e^{i k (x_j + v t)} / (s - rho k^2 v^2 + i c k v)] (v < v_cr keeps Re Den > 0).
    """
    _, _, _, c, rho = _track(params)
    den = beam.s - rho * (beam.k * v) ** 2 + 1j * c * beam.k * v
    return (2.0 / beam.L) * np.exp(1j * np.outer(beam.x0, beam.k)) / den


def _static_state(beam: _Beam, params: TrackParams, v: float, veh: MovingVehicle, law: _Law,
                  z0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Moving steady state at t = 0: (q [m], P [N], Q, Qd modal) with K q = G - E P and the
    contact law at w0 = A_ss P, A_ss the steady modal compliance (+ R) of the truncated beam."""
    S = _steady_modal(beam, params, v)
    phi0 = np.sin(np.outer(beam.x0, beam.k))
    A_ss = phi0 @ S.imag.T + beam.R
    n_d, n_c = veh.G.size, len(veh.wheels)
    E = np.zeros((n_d, n_c))
    E[list(veh.wheels), range(n_c)] = 1.0
    K = np.asarray(veh.K, dtype=float)
    P = np.full(n_c, float(np.sum(veh.G)) / n_c)
    for _ in range(100):
        if law.kind == "hertz":
            if np.any(P <= 0.0):
                raise ValueError("static equilibrium with an unloaded Hertz contact: use initial='rest'")
            xi = (P / law.C_H) ** (2.0 / 3.0)
            dxi = (2.0 / 3.0) * xi / P
        else:
            xi = np.zeros(n_c) if law.kind == "permanent" else P / law.k_c
            dxi = np.zeros(n_c) if law.kind == "permanent" else np.full(n_c, 1.0 / law.k_c)
        Mtx = np.block([[K, E], [E.T, -(A_ss + np.diag(dxi))]])
        rhs = np.concatenate((veh.G, z0 + xi - dxi * P))
        sol = np.linalg.solve(Mtx, rhs)
        q, P_new = sol[:n_d], sol[n_d:]
        done = np.max(np.abs(P_new - P)) <= 1e-14 * np.max(np.abs(P_new))
        P = P_new
        if done or law.kind != "hertz":
            break
    Q = P @ S.imag
    Qd = P @ (1j * v * beam.k * S).imag
    return q, P, Q, Qd


def _vehicle_map(veh: MovingVehicle, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newmark average acceleration for M q'' + C q' + K q = G - E P as the linear map
    y_{j+1} = Av y_j + bv - Bv P_{j+1} on y = (q, q', q'') (length 3 n_d).

    (M + h C/2 + h^2 K/4) q''_{j+1} = G - E P - C qd_f - K q_f with the predictors
    q_f = q + h q' + h^2 q''/4, qd_f = q' + h q''/2; then q_{j+1} = q_f + h^2 q''_{j+1}/4,
    q'_{j+1} = qd_f + h q''_{j+1}/2.
    """
    M, C, K, G = (np.asarray(a, dtype=float) for a in (veh.M, veh.C, veh.K, veh.G))
    n = G.size
    I, Z = np.eye(n), np.zeros((n, n))
    Kinv = np.linalg.inv(M + 0.5 * h * C + 0.25 * h * h * K)
    pred_q = np.hstack((I, h * I, 0.25 * h * h * I))  # q_f = pred_q @ y
    pred_qd = np.hstack((Z, I, 0.5 * h * I))
    acc = -Kinv @ (C @ pred_qd + K @ pred_q)  # q''_{j+1} = acc @ y + Kinv G - Kinv E P
    Av = np.vstack((pred_q + 0.25 * h * h * acc, pred_qd + 0.5 * h * acc, acc))
    g = Kinv @ G
    bv = np.concatenate((0.25 * h * h * g, 0.5 * h * g, g))
    KE = Kinv[:, list(veh.wheels)]
    Bv = np.vstack((0.25 * h * h * KE, 0.5 * h * KE, KE))
    return Av, bv, Bv


def _run(params: TrackParams, v: float, veh: MovingVehicle, law: _Law, z: np.ndarray,
         n_steps: int, h: float, beam: _Beam, initial: str) -> dict:
    """Trapezoidal rule on modes + vehicle; the n_c contact forces solved exactly per step.

    Per mode x = (q, q'): x_{j+1} = T x_j + S (F_j + F_{j+1}), F = (2/L) sum_i phi_i P_i (module
    doc).  ``z`` is (n_c, n_steps+1) [m].
    """
    _, _, _, c, rho = _track(params)
    n_c, N = beam.x0.size, beam.k.size
    om2, gam = beam.s / rho, c / rho
    D = 1.0 + 0.5 * h * gam + 0.25 * h * h * om2
    T0 = np.vstack(((1.0 + 0.5 * h * gam - 0.25 * h * h * om2) / D, -h * om2 / D))  # x q
    T1 = np.vstack((h / D, (1.0 - 0.5 * h * gam - 0.25 * h * h * om2) / D))  # x q'
    E = np.vstack(((2.0 / beam.L) * h * h / (4.0 * rho * D), (2.0 / beam.L) * h / (2.0 * rho * D)))
    E0 = E[0]
    Av, bv, Bv = _vehicle_map(veh, h)
    w = np.asarray(veh.wheels)
    n_d = veh.G.size
    Hv = Bv[w, :]  # wheel displacement per unit contact force over one step
    R = beam.R

    theta0 = np.outer(beam.x0, beam.k)
    kvh = beam.k * (v * h)
    rot = np.exp(1j * kvh)
    Zc = np.exp(1j * theta0)
    Phi = Zc.imag.copy()
    X = np.zeros((2, N))
    if initial == "static":
        q, P, X[0], X[1] = _static_state(beam, params, v, veh, law, z[:, 0])
        xi = q[w] - Phi @ X[0] - R @ P - z[:, 0]
    else:
        q = np.zeros(n_d)
        P, xi, _ = _solve_contact(law, q[w] - z[:, 0], R, np.zeros(n_c))
    f0 = np.asarray(veh.G, dtype=float) - np.asarray(veh.K, dtype=float) @ q
    f0[w] -= P
    y = np.concatenate((q, np.zeros(n_d), np.linalg.solve(np.asarray(veh.M, dtype=float), f0)))
    F = P @ Phi

    P_out = np.empty((n_steps + 1, n_c))
    w0_out = np.empty((n_steps + 1, n_c))
    y_out = np.empty((n_steps + 1, 3 * n_d))
    P_out[0], w0_out[0], y_out[0] = P, Phi @ X[0] + R @ P, y
    zT = np.ascontiguousarray(z.T)
    xi_prev, newton_its = xi, 0
    Xf, buf, PhiE = np.empty((2, N)), np.empty((2, N)), np.empty((n_c, N))
    for j in range(1, n_steps + 1):
        if j % RESYNC == 0:
            Zc = np.exp(1j * (theta0 + kvh * j))
        else:
            Zc *= rot
        Phi = np.ascontiguousarray(Zc.imag)
        np.multiply(T0, X[0], out=Xf)  # modal state at t_j without the new loads
        np.multiply(T1, X[1], out=buf)
        Xf += buf
        np.multiply(E, F, out=buf)
        Xf += buf
        a_free = Phi @ Xf[0]
        np.multiply(Phi, E0, out=PhiE)
        B = PhiE @ Phi.T + R  # rail compliance of the step at the contacts
        yf = Av @ y + bv  # vehicle at t_j without the new loads
        s = yf[w] - a_free - zT[j]
        P, xi_new, its = _solve_contact(law, s, Hv + B, 2.0 * xi - xi_prev)
        newton_its += its
        xi_prev, xi = xi, xi_new
        F = P @ Phi
        np.multiply(E, F, out=buf)
        np.add(Xf, buf, out=X)
        y = yf - Bv @ P
        P_out[j], w0_out[j], y_out[j] = P, a_free + B @ P, y
    return dict(P=P_out.T.copy(), w0=w0_out.T.copy(), q=y_out[:, :n_d].T.copy(),
                newton_iterations=newton_its)


def _checked(name: str, value: float, unit: str, allow_zero: bool = False) -> float:
    x = float(value)
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be finite and {rng} {unit}, got {value!r}")
    return x


def reference_run(params: TrackParams, v: float, vehicle: MovingVehicle, t_end: float, dt: float,
                  contact: str = "hertz", C_H: float = 98.92e9, k_c: float = 1.5e9,
                  irregularity: Callable[[np.ndarray], np.ndarray] | None = None,
                  initial: str = "rest", length: float | None = None,
                  n_modes: int | None = None) -> tuple[MultiReferenceResult, dict]:
    """:func:`multi_oscillator_reference` plus a dict of run data (L, N, h, x0, R, Newton
    iterations, wall time [s])."""
    import time

    t_wall = time.perf_counter()
    v = _check_speed(params, v)
    t_end, dt = _checked("t_end", t_end, "s"), _checked("dt", dt, "s")
    if dt > t_end:
        raise ValueError(f"`dt` = {dt} s must not exceed `t_end` = {t_end} s")
    if contact not in ("hertz", "linear", "permanent"):
        raise ValueError(f'`contact` must be "hertz", "linear" or "permanent", got {contact!r}')
    if initial not in ("rest", "static"):
        raise ValueError(f'`initial` must be "rest" or "static", got {initial!r}')
    law = _Law(contact, _checked("C_H", C_H, "N/m^1.5"), _checked("k_c", k_c, "N/m"))
    a = np.asarray(vehicle.trailing, dtype=float)
    L = default_length(v, t_end, vehicle.trailing) if length is None else _checked("length", length, "m")
    N = default_n_modes(L) if n_modes is None else int(n_modes)
    if N < 1 or N != n_modes and n_modes is not None:
        raise ValueError(f"`n_modes` must be a positive integer, got {n_modes!r}")
    travel = v * t_end
    x_s = 0.5 * (L - travel + a.max())  # trajectories [x_s - max a, x_s + v t_end] centred
    if not (x_s - a.max() > 0.0 and x_s + travel < L):
        raise ValueError(f"the contact trajectories do not fit on the beam of `length` {L} m")
    EI, K1, K0, _, _ = _track(params)
    k = np.arange(1, N + 1, dtype=float) * (math.pi / L)
    beam = _Beam(L, k, (EI * k * k + K1) * k * k + K0, x_s - a,
                 residual_flexibility_matrix(params, L, N, a))
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    h = t_end / n_steps
    t = np.arange(n_steps + 1) * h
    if irregularity is None:
        z = np.zeros((a.size, n_steps + 1))
    else:
        z = np.asarray(irregularity(v * t[None, :] - a[:, None]), dtype=float)
        if z.shape != (a.size, n_steps + 1) or not np.all(np.isfinite(z)):
            raise ValueError("`irregularity` must map positions [m] to finite z [m] of the same shape")
    out = _run(params, v, vehicle, law, z, n_steps, h, beam, initial)
    res = MultiReferenceResult(t=t, P=out["P"], w0=out["w0"], q=out["q"])
    info = dict(length=L, n_modes=N, h=h, x0=beam.x0, R=beam.R,
                newton_iterations=out["newton_iterations"], wall_time=time.perf_counter() - t_wall)
    return res, info


def multi_oscillator_reference(params: TrackParams, v: float, vehicle: MovingVehicle, t_end: float,
                               dt: float, contact: str = "hertz", C_H: float = 98.92e9,
                               k_c: float = 1.5e9,
                               irregularity: Callable[[np.ndarray], np.ndarray] | None = None,
                               initial: str = "rest", length: float | None = None,
                               n_modes: int | None = None) -> MultiReferenceResult:
    """Monolithic reference for ``vehicle`` moving at ``v`` [m/s] on the Eq. 1 rail.

    params : track (Table 1 defaults; K1 = G_P H_P honoured).  t_end, dt : end time and step [s]
    (dt is reduced so that t_end is a whole number of steps).  contact : "hertz" (Eq. 16,
    P = C_H xi^1.5 for xi > 0, else 0; C_H [N/m^1.5]), "linear" (bilateral P = k_c xi, k_c [N/m])
    or "permanent" (xi = 0).  irregularity : z(x) [m] of the along-track position x = v t - a_i
    (e.g. :func:`corrugation`), positive downward.  initial : "rest" (zero deflections and
    velocities, loads applied suddenly at t = 0) or "static" (moving steady state).
    length [m], n_modes : beam length and number of sine modes (defaults: module doc).
    """
    return reference_run(params, v, vehicle, t_end, dt, contact, C_H, k_c, irregularity, initial,
                         length, n_modes)[0]


def richardson(coarse: MultiReferenceResult, fine: MultiReferenceResult) -> MultiReferenceResult:
    """(4 f(h/2) - f(h)) / 3 on the coarse grid: runs at dt and dt/2 (same everything else).

    The scheme is second order (measured ratio 3.8-4.0 per halving in the corrugated two-chain
    case), so this removes the h^2 term; valid while the solution is smooth (no contact loss).
    """
    n = coarse.t.size - 1
    if fine.t.size - 1 != 2 * n or not np.allclose(fine.t[::2], coarse.t, rtol=0.0, atol=1e-12):
        raise ValueError("`fine` must be the same run on the grid refined by exactly 2")
    def ex(c, f):
        return (4.0 * f[:, ::2] - c) / 3.0

    return MultiReferenceResult(t=coarse.t.copy(), P=ex(coarse.P, fine.P),
                                w0=ex(coarse.w0, fine.w0), q=ex(coarse.q, fine.q))
