"""Independent monolithic reference for the coupled *quasi-static* wheel–rail model.

This module deliberately imports nothing from the package's physics (``track_model``,
``vehicle_model``, ...): every equation is written out here with numpy/scipy so that the
package's co-simulation can be checked against it.

Model (SI units; deflections positive downward; contact force P positive in compression)
--------------------------------------------------------------------------------------
Track (paper Eq. 5), quasi-static in the moving frame::

    w0(t) = alpha0 * P(t),
    alpha0 = alpha(0; v) = (1/2pi) int_R dk / (EI k^4 + (K1 - rho v^2) k^2 - i c v k + K0)  [m/N]

The integrand's imaginary part is odd in k and integrates to zero; alpha0 is computed by
adaptive quadrature of the (even) real part, see :func:`alpha0_quad`.

Vehicle: a chain of N masses ``m[0..N-1]`` (``m[0]`` is the wheel) with springs ``k[i]`` and
dashpots ``c[i]`` between masses i and i+1::

    M x'' + C x' + K x = G - e_0 P

Gravity ``"wheel"`` (paper Eq. 8): G = P0 e_0 with P0 = sum(m) g, sprung masses weightless;
``"each"``: G_i = m_i g.

Irregularity z(x) at x = v t, positive downward; the corrugation of Eq. 18 is
z = -(e/2) (1 - cos(2 pi x / lambda)) for x_z1 <= x <= x_z2, else 0.

Contact, with s = x_0 - z = xi + w0 and xi = x_0 - w0 - z (Eq. 17):

* ``"hertz"`` (Eq. 16): P = C_H xi^(3/2) for xi > 0, else 0.  With w0 = alpha0 P,
  y = sqrt(xi) solves alpha0 C_H y^3 + y^2 - s = 0 (unique positive root for s > 0).
* ``"linear"``: bilateral P = k_c xi, i.e. P = k_c s / (1 + k_c alpha0).
* ``"permanent"`` (Eq. 7-8): xi = 0, P = s / alpha0.

Contact loss / regain (s = 0, equivalently xi = 0) are located as ``solve_ivp`` events and the
integration is restarted there, as it is at the corrugation ends x_z1, x_z2 (where z'' jumps),
so that the integrator never steps across a kink of the right-hand side.

Stiffness: against the quasi-static track the Hertz spring is in series with the softer track
spring 1/alpha0 (~2e7 N/m), so the fastest mode in contact is ~25 Hz and in free flight the
wheel only has k_1 (~12 Hz).  Nothing is stiff: the explicit 8th-order ``DOP853`` is the
default (measured on fig7c: 1.1 s vs 7.2 s for ``Radau`` at rtol 1e-10, same result
to 5e-11 in w_bar; the run is limited by ``max_step``, not by the tolerance).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy import integrate

G_EARTH: float = 9.81  #: gravitational acceleration [m/s^2]
C_H_TABLE1: float = 98.92e9  #: Hertz constant of Table 1 [N/m^1.5]
M_TABLE1: tuple[float, float, float] = (1125.0, 2000.0, 6875.0)  #: masses [kg] (wheel first)
K_TABLE1: tuple[float, float] = (6.3e6, 390e3)  #: suspension springs [N/m]
C_TABLE1: tuple[float, float] = (23e3, 20e3)  #: suspension dashpots [N.s/m]
V_TABLE1: float = 100.0  #: vehicle speed [m/s]
#: paper's corrugation (e [m], x_z1 [m], x_z2 [m], wavelength [m])
CORRUGATION_PAPER: tuple[float, float, float, float] = (0.35e-3, 20.0, 40.0, 1.0)


# --------------------------------------------------------------------------------------
# Track
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RefTrack:
    """Rail on a Pasternak shear layer over a viscoelastic Winkler layer (Table 1 defaults).

    E [Pa], I [m^4], rho [kg/m], K0 [N/m^2], c [N.s/m^2], G_P [Pa], H_P [m]; K1 = G_P H_P [N].
    """

    E: float = 210e9
    I: float = 3055e-8
    rho: float = 60.0
    K0: float = 4.08e6
    c: float = 1.56e3
    G_P: float = 43.3e6
    H_P: float = 0.3

    @property
    def EI(self) -> float:
        """Bending stiffness [N.m^2]."""
        return self.E * self.I

    @property
    def K1(self) -> float:
        """Shear-layer parameter G_P H_P [N]."""
        return self.G_P * self.H_P


def alpha0_quad(track: RefTrack = RefTrack(), v: float = V_TABLE1) -> float:
    """alpha(0; v) [m/N] by adaptive quadrature of the real part of Eq. 5's integrand.

    Re(1/D) = Re(D)/|D|^2 is even in k, so alpha0 = (1/pi) int_0^inf Re(D)/|D|^2 dk.  The range
    is split at a few multiples of the foundation wavenumber beta = (K0/(4 EI))^(1/4) so that
    ``quad`` resolves the peak; the tail is integrated on [k_hi, inf) by QUADPACK's transform.
    """
    EI, K0, K1, rho, c = track.EI, track.K0, track.K1, track.rho, track.c
    a2 = K1 - rho * v * v
    b1 = c * v

    def re_inv_d(k: float) -> float:
        k2 = k * k
        re = EI * k2 * k2 + a2 * k2 + K0
        im = -b1 * k
        return re / (re * re + im * im)

    beta = (K0 / (4.0 * EI)) ** 0.25
    edges = [0.0, 0.5 * beta, beta, 2.0 * beta, 5.0 * beta, 20.0 * beta]
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        val, _ = integrate.quad(re_inv_d, lo, hi, epsabs=0.0, epsrel=1e-13, limit=200)
        total += val
    val, _ = integrate.quad(re_inv_d, edges[-1], np.inf, epsabs=0.0, epsrel=1e-13, limit=200)
    total += val
    return total / math.pi


def alpha0_residues(track: RefTrack = RefTrack(), v: float = V_TABLE1) -> float:
    """alpha(0; v) [m/N] by residues (cross-check for :func:`alpha0_quad`; requires c > 0).

    D(k) = EI k^4 + (K1 - rho v^2) k^2 - i c v k + K0; closing the contour in the upper half
    plane, alpha0 = i * sum_{Im k_j > 0} 1/D'(k_j).
    """
    coeffs = np.array([track.EI, 0.0, track.K1 - track.rho * v * v, -1j * track.c * v, track.K0])
    roots = np.roots(coeffs)
    up = roots[roots.imag > 0]
    return float((1j * np.sum(1.0 / np.polyval(np.polyder(coeffs), up))).real)


# --------------------------------------------------------------------------------------
# Irregularity
# --------------------------------------------------------------------------------------
def corrugation_tuple(corrugation: bool | None | Sequence[float]) -> tuple[float, float, float, float] | None:
    """Normalise the ``corrugation`` argument: True -> the paper's, False/None -> none."""
    if corrugation is None or corrugation is False:
        return None
    if corrugation is True:
        return CORRUGATION_PAPER
    e, xz1, xz2, lam = (float(q) for q in corrugation)
    if not (lam > 0 and xz2 >= xz1):
        raise ValueError(f"bad corrugation (e, x_z1, x_z2, wavelength) = {corrugation!r}")
    return (e, xz1, xz2, lam)


def corrugation_z(x: np.ndarray | float, corr: tuple[float, float, float, float] | None) -> np.ndarray:
    """Eq. 18: z(x) = -(e/2)(1 - cos(2 pi x/lambda)) on [x_z1, x_z2], else 0 [m] (positive down)."""
    x = np.asarray(x, dtype=float)
    if corr is None:
        return np.zeros_like(x)
    e, xz1, xz2, lam = corr
    inside = (x >= xz1) & (x <= xz2)
    return np.where(inside, -0.5 * e * (1.0 - np.cos(2.0 * np.pi * x / lam)), 0.0)


# --------------------------------------------------------------------------------------
# Contact
# --------------------------------------------------------------------------------------
def hertz_solve(s: float, alpha0: float, C_H: float) -> tuple[float, float]:
    """Solve the Hertz contact against the quasi-static track for (P [N], xi [m]).

    s = x_0 - z [m] is the wheel position relative to the undeformed rail surface.  For s > 0,
    y = sqrt(xi) is the unique positive root of f(y) = a y^3 + y^2 - s with a = alpha0 C_H.
    f is increasing and convex on y > 0, and both sqrt(s) and (s/a)^(1/3) bound the root from
    above, so Newton started from their minimum converges monotonically (no overshoot).
    """
    if s <= 0.0:
        return 0.0, 0.0
    a = alpha0 * C_H
    y = min(math.sqrt(s), (s / a) ** (1.0 / 3.0))
    for _ in range(60):
        f = (a * y + 1.0) * y * y - s
        dy = f / (y * (3.0 * a * y + 2.0))
        y -= dy
        if abs(dy) <= 1e-15 * y:
            break
    xi = y * y
    return C_H * xi * y, xi


def contact_force(s: float, contact: str, alpha0: float, C_H: float, k_c: float) -> float:
    """Contact force P [N] as a function of s = x_0 - z [m] for the given contact law."""
    if contact == "hertz":
        return hertz_solve(s, alpha0, C_H)[0]
    if contact == "linear":
        return k_c * s / (1.0 + k_c * alpha0)
    if contact == "permanent":
        return s / alpha0
    raise ValueError(f'contact must be "hertz" | "linear" | "permanent", got {contact!r}')


def contact_compression(P: float, contact: str, C_H: float, k_c: float) -> float:
    """Contact compression xi [m] carried by force P [N] (static use)."""
    if contact == "hertz":
        return (max(P, 0.0) / C_H) ** (2.0 / 3.0)
    if contact == "linear":
        return P / k_c
    return 0.0


# --------------------------------------------------------------------------------------
# Vehicle matrices
# --------------------------------------------------------------------------------------
def chain_matrices(m: Sequence[float], k: Sequence[float],
                   c: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass [kg], damping [N.s/m] and stiffness [N/m] matrices of the free chain."""
    m = np.asarray(m, dtype=float)
    n = m.size
    k = np.asarray(k, dtype=float).reshape(-1)
    c = np.asarray(c, dtype=float).reshape(-1)
    if k.size != n - 1 or c.size != n - 1:
        raise ValueError(f"need N-1 = {n - 1} springs and dashpots, got {k.size} and {c.size}")
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i in range(n - 1):
        for A, val in ((K, k[i]), (C, c[i])):
            A[i, i] += val
            A[i + 1, i + 1] += val
            A[i, i + 1] -= val
            A[i + 1, i] -= val
    return np.diag(m), C, K


def gravity_vector(m: Sequence[float], gravity: str, g: float = G_EARTH) -> np.ndarray:
    """External load vector G [N]: ``"wheel"`` (P0 on m[0]) or ``"each"`` (m_i g on each)."""
    m = np.asarray(m, dtype=float)
    if gravity == "wheel":
        G = np.zeros_like(m)
        G[0] = m.sum() * g
        return G
    if gravity == "each":
        return m * g
    raise ValueError(f'gravity must be "wheel" | "each", got {gravity!r}')


def static_state(m: Sequence[float], k: Sequence[float], G: np.ndarray, contact: str, alpha0: float,
                 C_H: float, k_c: float, z0: float = 0.0) -> np.ndarray:
    """Static equilibrium positions x [m] (P = sum(G) = P0, wheel at z0 + alpha0 P0 + xi)."""
    P0 = float(np.sum(G))
    n = len(m)
    x = np.zeros(n)
    x[0] = z0 + alpha0 * P0 + contact_compression(P0, contact, C_H, k_c)
    for i in range(n - 1):
        x[i + 1] = x[i] + float(np.sum(G[i + 1:])) / float(k[i])
    return x


# --------------------------------------------------------------------------------------
# Monolithic run
# --------------------------------------------------------------------------------------
@dataclass
class _Rhs:
    """First-order right-hand side y = (x, x') for solve_ivp."""

    Minv: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    v: float
    corr: tuple[float, float, float, float] | None
    contact: str
    alpha0: float
    C_H: float
    k_c: float
    n: int
    nfev: int = field(default=0)

    def z(self, t: float) -> float:
        return float(corrugation_z(self.v * t, self.corr))

    def s(self, t: float, y: np.ndarray) -> float:
        return float(y[0] - self.z(t))

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.nfev += 1
        n = self.n
        x, xd = y[:n], y[n:]
        P = contact_force(y[0] - self.z(t), self.contact, self.alpha0, self.C_H, self.k_c)
        f = self.G - self.C @ xd - self.K @ x
        f[0] -= P
        return np.concatenate((xd, self.Minv @ f))


def reference_run(
    m: Sequence[float] = M_TABLE1,
    k: Sequence[float] = K_TABLE1,
    c: Sequence[float] = C_TABLE1,
    *,
    contact: str = "hertz",
    gravity: str = "wheel",
    initial: str = "rest",
    corrugation: bool | None | Sequence[float] = False,
    t_end: float = 0.6,
    t_eval: np.ndarray | None = None,
    v: float = V_TABLE1,
    track: RefTrack = RefTrack(),
    alpha0: float | None = None,
    C_H: float = C_H_TABLE1,
    k_c: float | None = None,
    g: float = G_EARTH,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-14,
    max_step: float | None = None,
) -> dict[str, Any]:
    """Integrate the coupled vehicle + quasi-static-track model monolithically.

    Parameters
    ----------
    m, k, c : masses [kg] (``m[0]`` = wheel), springs [N/m] and dashpots [N.s/m] of the chain.
    contact : ``"hertz"`` | ``"linear"`` | ``"permanent"``.
    gravity : ``"wheel"`` (paper Eq. 8) | ``"each"``.
    initial : ``"rest"`` (x = x' = 0 at t = 0, the paper's sudden load) | ``"static"``.
    corrugation : True (paper's Eq. 18 corrugation), False/None, or (e, x_z1, x_z2, wavelength) [m].
    t_end : end time [s].  t_eval : output times [s] in [0, t_end] (default 0.1 ms grid).
    v : speed [m/s].  track : :class:`RefTrack`.  alpha0 : override the track receptance [m/N]
        (default :func:`alpha0_quad`).  C_H : Hertz constant [N/m^1.5].
    k_c : linear contact stiffness [N/m] (default: linearised Hertz 1.5 C_H^(2/3) P0^(1/3)).
    method, rtol, atol : ``solve_ivp`` settings; atol [m] applies to displacements, the
        velocity components get atol * 2*pi*100 Hz [m/s].
    max_step : [s]; default 1/20 of the corrugation period (or 0.5 ms without corrugation).

    Returns
    -------
    dict with ``t`` [s], ``w0`` [m] (rail under the wheel), ``x`` [m] (N x len(t) mass
    positions), ``xd`` [m/s], ``P`` [N], ``xi`` [m], ``z`` [m], ``w_bar`` (w0 / w_static),
    ``x_bar``, ``P_bar`` (P / P0), scalars ``alpha0`` [m/N], ``P0`` [N], ``w_static`` [m],
    ``loss_intervals`` (list of (t_loss, t_regain) [s]; t_regain = nan if still airborne),
    ``events`` (list of (t, "loss"|"regain")), ``nfev``, ``wall_time`` [s].
    """
    t_start_wall = time.perf_counter()
    if initial not in ("rest", "static"):
        raise ValueError(f'initial must be "rest" | "static", got {initial!r}')
    if contact not in ("hertz", "linear", "permanent"):
        raise ValueError(f'contact must be "hertz" | "linear" | "permanent", got {contact!r}')
    Mm, C, K = chain_matrices(m, k, c)
    n = Mm.shape[0]
    G = gravity_vector(m, gravity, g)
    P0 = float(np.sum(m) * g)
    a0 = alpha0_quad(track, v) if alpha0 is None else float(alpha0)
    kc = 1.5 * C_H ** (2.0 / 3.0) * P0 ** (1.0 / 3.0) if k_c is None else float(k_c)
    corr = corrugation_tuple(corrugation)
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(round(t_end / 1e-4)) + 1)
    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.size and (t_eval.min() < 0.0 or t_eval.max() > t_end * (1 + 1e-12)):
        raise ValueError("t_eval must lie in [0, t_end]")
    if max_step is None:
        max_step = (corr[3] / v / 20.0) if corr is not None else 5e-4

    rhs = _Rhs(np.diag(1.0 / np.asarray(m, float)), C, K, G, v, corr, contact, a0, C_H, kc, n)
    z0 = rhs.z(0.0)
    if initial == "rest":
        y0 = np.zeros(2 * n)
    else:
        y0 = np.concatenate((static_state(m, k, G, contact, a0, C_H, kc, z0), np.zeros(n)))

    # breakpoints where z'' jumps
    breaks = [0.0]
    if corr is not None:
        for xb in (corr[1], corr[2]):
            tb = xb / v
            if 0.0 < tb < t_end:
                breaks.append(tb)
    breaks.append(t_end)
    breaks = sorted(set(breaks))

    w_scale = max(P0 * a0, 1e-12)
    atol_vec = np.concatenate((np.full(n, atol), np.full(n, atol * 2 * np.pi * 100.0)))

    # initial contact mode (only matters for hertz: events are one-directional per mode)
    unilateral = contact == "hertz"
    if unilateral:
        s_init = y0[0] - z0
        if s_init > 0:
            in_contact = True
        elif s_init < 0:
            in_contact = False
        else:
            # s = 0: contact if the wheel is about to press into the rail
            acc0 = rhs(0.0, y0)[n]
            sd0 = y0[n] - (rhs.z(1e-9) - z0) / 1e-9
            in_contact = sd0 > 0 or (sd0 == 0 and acc0 >= 0)
    else:
        in_contact = True

    events: list[tuple[float, str]] = []
    out_y = np.full((2 * n, t_eval.size), np.nan)
    t0 = 0.0
    y = y0.copy()
    seg_i = 0
    tiny = 1e-13 * max(t_end, 1.0)
    max_events = 100_000
    while t0 < t_end - tiny:
        if len(events) > max_events:
            raise RuntimeError(f"more than {max_events} contact events before t = {t0} s (grazing?)")
        while breaks[seg_i + 1] <= t0 + tiny:
            seg_i += 1
        t1 = breaks[seg_i + 1]

        def ev(t: float, yy: np.ndarray) -> float:
            return rhs.s(t, yy) / w_scale

        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1.0 if in_contact else 1.0  # type: ignore[attr-defined]
        sol = integrate.solve_ivp(
            rhs, (t0, t1), y, method=method, rtol=rtol, atol=atol_vec, max_step=max_step,
            events=[ev] if unilateral else None, dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {sol.t[-1]}: {sol.message}")
        t_stop = float(sol.t[-1])
        mask = (t_eval >= t0 - tiny) & (t_eval <= t_stop + tiny)
        if np.any(mask):
            out_y[:, mask] = sol.sol(np.clip(t_eval[mask], t0, t_stop))
        y = sol.y[:, -1].copy()
        if sol.status == 1:  # contact event
            events.append((t_stop, "loss" if in_contact else "regain"))
            in_contact = not in_contact
        t0 = t_stop

    x = out_y[:n]
    xd = out_y[n:]
    z = corrugation_z(v * t_eval, corr)
    s = x[0] - z
    P = np.array([contact_force(si, contact, a0, C_H, kc) for si in s])
    w0 = a0 * P
    xi = s - w0

    loss_intervals: list[tuple[float, float]] = []
    t_loss: float | None = None
    for te, kind in events:
        if kind == "loss":
            t_loss = te
        elif t_loss is not None:
            loss_intervals.append((t_loss, te))
            t_loss = None
    if t_loss is not None:
        loss_intervals.append((t_loss, float("nan")))

    w_static = P0 * a0
    return dict(
        t=t_eval, w0=w0, x=x, xd=xd, P=P, xi=xi, z=z,
        w_bar=w0 / w_static, x_bar=x / w_static, P_bar=P / P0,
        alpha0=a0, P0=P0, w_static=w_static, k_c=kc,
        loss_intervals=loss_intervals, events=events,
        nfev=rhs.nfev, wall_time=time.perf_counter() - t_start_wall,
    )


# --------------------------------------------------------------------------------------
# The paper's Figure 7 / 8 cases
# --------------------------------------------------------------------------------------
PAPER_CASES: tuple[str, ...] = ("fig7a", "fig7b", "fig7c", "fig8a", "fig8b", "fig8c")


def paper_case(name: str) -> dict[str, Any]:
    """Keyword arguments of :func:`reference_run` for the paper's Fig. 7/8 panels.

    fig7* undamped (c = 0), fig8* damped (Table 1 c); a = permanent contact, b = Hertz,
    c = Hertz over the Eq. 18 corrugation; all gravity "wheel", initial "rest", t in [0, 0.6] s.
    """
    if name not in PAPER_CASES:
        raise ValueError(f"case must be one of {PAPER_CASES}, got {name!r}")
    damped = name.startswith("fig8")
    panel = name[-1]
    return dict(
        m=M_TABLE1,
        k=K_TABLE1,
        c=C_TABLE1 if damped else (0.0, 0.0),
        contact="permanent" if panel == "a" else "hertz",
        gravity="wheel",
        initial="rest",
        corrugation=(panel == "c"),
        t_end=0.6,
    )


def contact_energy(P: np.ndarray, xi: np.ndarray, contact: str, alpha0: float, C_H: float, k_c: float) -> np.ndarray:
    """Potential energy [J] stored in the contact spring and the quasi-static track spring.

    U = int P ds with s = xi + alpha0 P: Hertz (2/5) C_H xi^(5/2) + alpha0 P^2/2; linear
    P^2/(2 k_c) + alpha0 P^2/2; permanent alpha0 P^2/2.
    """
    P = np.asarray(P, float)
    xi = np.asarray(xi, float)
    track = 0.5 * alpha0 * P * P
    if contact == "hertz":
        return track + 0.4 * C_H * np.clip(xi, 0.0, None) ** 2.5
    if contact == "linear":
        return track + 0.5 * P * P / k_c
    return track
