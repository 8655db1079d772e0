"""Rail response under n moving contacts (paper Eq. 5 generalised; quasi-static and dynamic).

Contact i sits at xi_i = -a_i in the moving frame (contact 1 leads, a_1 = 0); the rail
deflection under it is u_i = sum_j (h(xi_i - xi_j, .) * P_j)(t), with alpha(Omega; v, xi) of
:mod:`track_model.offset_receptance` the transform of h(xi, .).  The protocol of
:class:`track_model.component.RailResponse`, on vectors: ``initial(P) -> state``,
``deflections(state, P) -> u`` [m] (irregularity not included), ``advance(state, P_start,
P_end, h) -> state``, plus the compliance d u(t + h) / d P_end a coupling solver needs.

* :class:`QuasiStaticMultiResponse`: u = A P, A_ij = alpha(0; v, xi_i - xi_j) (Eq. 5-6).
* :class:`DynamicMultiResponse`: one stable rational fit per distinct offset (at most
  n(n-1)+1), the pole–residue model of :mod:`track_model.pole_residue` (relaxed vector
  fitting, Gustavsen & Semlyen 1999) as in :mod:`track_model.realisation`, with h(xi, 0) = 0
  and the static value alpha(0; v, xi) imposed exactly; each pair (i, j) carries the modes
  of its offset driven by P_j, advanced exactly for P linear over a step: O(number of modes)
  per step, no history.

Offsets xi != 0: alpha(Omega; v, xi) ~ e^{i k(Omega) xi} oscillates in Omega, with
|xi| sqrt(Omega/a)/2pi turns up to Omega (a = sqrt(EI/rho)): the Euler–Bernoulli beam's
dispersive precursor.  Fitting it to a tolerance tol (max |alpha_fit - alpha| <= tol alpha(0; v)
over the band where |alpha| can exceed tol alpha(0; v)) takes about one pole pair per turn, so
far offsets cost more poles; ``coupling_tol`` (default 1e-4) sets the cross terms apart from the
self term (``tol``, default that of track_model.realisation).

Truncation.  A coupling whose |alpha(Omega; v, xi)| stays below coupling_tol * alpha(0; v) on the
whole band (sampled to twice its edge, beyond which |alpha| < coupling_tol alpha(0; v) / 2.8) is
DROPPED: for any harmonic load the neglected response is below that bound, which
:attr:`DynamicMultiResponse.dropped` records per pair.  Caution: on the lightly damped Table 1
track (gamma = c/2rho = 13 1/s) waves just above the radiation threshold (41 Hz) carry the
coupling far: sup |alpha(Omega; 100 m/s, 18 m)| = 0.76 alpha(0) at 45 Hz, 1.3e-2 alpha(0) at 200 m
(~175 Hz); only the STATIC
coupling decays fast (1.5e-5 at 18 m).  Couplings that can be neither dropped nor fitted within
``max_pairs`` raise ``ValueError``.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .offset_receptance import (
    alpha_offset,
    check_trailing,
    deflection_line,
    receptance_matrix,
)
from .params import TrackParams, check_speed
from .pole_residue import (
    PoleResidueFit,
    constrained_residues,
    foh_coefficients,
    frozen,
    relocate_poles,
)
from .realisation import DEFAULT_TOL, _band, fit_receptance
from .receptance import alpha0

#: Default tolerance of the cross terms, relative to alpha(0; v): 1e-4 keeps each coupling's
#: error at 1e-4 of the contact's own static deflection (3e-4 of the 2.5 m bogie coupling).
DEFAULT_COUPLING_TOL = 1e-4
_MAX_PAIRS = 160  # pole pairs per offset (about one per turn of the phase, ~20 m at 1e-4)
_DPHASE = 0.2  # rad of phase xi sqrt(Omega/a) between samples: resolves the turns
_EXTEND = 2.0  # samples reach _EXTEND x the band edge; poles are kept inside that radius
_N_LOG = 12  # log-spaced starting poles (the resonant part); the rest follow the phase
_VF_PASSES = 12  # relocation passes per pole count at most; the first within tol is kept
_STALL = 2  # passes without a 10 % better error end an attempt (converged above tol)
_N_STEP = 4  # pole pairs added per attempt
_MARGIN = 8  # pairs added to the phase-turn count for the first attempt: the Table 1 track's
#              offsets 2.5-20.5 m (v = 100 m/s) need 4-8 more; a failed attempt costs ~all passes
_MAX_ATTEMPTS = 10  # attempts per offset (VF from ~turns + 40 pairs: it converges well before)


@dataclass(frozen=True, eq=False)
class OffsetFit(PoleResidueFit):
    """The fit of alpha(Omega; v, xi) between contacts at offset xi (:func:`fit_offset_receptance`).

    xi           offset [m] (receiver minus source, moving frame)
    static       alpha(0; v, xi) [m/N], reproduced exactly; sum r = 0 (h(xi, 0) = 0)
    alpha_ref    alpha(0; v, 0) [m/N], the scale of the errors
    alpha_error  max |alpha_fit - alpha| / alpha_ref on the samples and check points
    sup_alpha    max |alpha(Omega; v, xi)| / alpha_ref over the band (the H-infinity size)
    omega_max    band edge [rad/s]; dropped: no poles, the coupling is neglected
    """

    xi: float
    static: float
    alpha_ref: float
    alpha_error: float
    sup_alpha: float
    omega_max: float

    @property
    def dropped(self) -> bool:
        """No poles: the coupling is neglected (its size ``sup_alpha`` bounds the error)."""
        return self.poles.size == 0


def _samples(params: TrackParams, v: float, xi: float, tol: float, a_ref: float):
    """Fitting frequencies (the realisation band, extended, plus a grid uniform in the phase
    xi sqrt(Omega/a)) and check frequencies (midpoints, and out to twice the samples)."""
    om_b, Om = _band(params, v, tol, a_ref)
    om_hi = _EXTEND * om_b
    a = math.sqrt(params.EI / params.rho)  # flexural wave constant [m^2/s]
    n = int(math.sqrt(om_hi / a) * abs(xi) / _DPHASE)
    phase_grid = np.linspace(0, math.sqrt(om_hi), n + 2) ** 2
    Om = np.unique(np.r_[Om, np.geomspace(om_b, om_hi, 30), phase_grid])
    chk = np.r_[np.sqrt(Om[1:-1] * Om[2:]), 0.5 * (Om[1:] + Om[:-1]),
                np.geomspace(om_hi, 2 * om_hi, 100)]
    return om_b, Om, chk


def _vf_attempt(s, f, chk, f_chk, n_pairs, om_hi, static, gamma, target):
    """Relaxed VF from log + phase-spaced starting poles; (error, poles, residues) of the first
    stable pass within ``target`` [m/N], else of the best pass once the error has stopped
    improving (_STALL passes) or after _VF_PASSES.  Poles right of Re p = -gamma are moved
    onto it: every mode of Eq. 1 decays at least like e^{-gamma t} (h(xi, t) e^{gamma t} is
    the Green's function of an undamped track), so alpha is analytic for Re(i Omega) > -gamma."""
    lo, sc = s.imag[s.imag > 0][0], 1j * chk
    n_ph = max(n_pairs - _N_LOG, 0)
    im = np.r_[np.geomspace(lo, om_hi, min(_N_LOG, n_pairs)),
               np.linspace(math.sqrt(lo), math.sqrt(om_hi), n_ph + 2)[1:-1] ** 2]
    poles = -im / 50.0 + 1j * im
    best, stall = (math.inf, None, None), 0
    for _ in range(_VF_PASSES):
        poles = relocate_poles(s, f, poles, om_hi)
        poles = np.where(poles.real > -gamma, -gamma + 1j * poles.imag, poles)
        res = constrained_residues(s, f, poles, static)
        fit = PoleResidueFit(poles, res, np.where(poles.imag > 0, 2.0, 1.0))
        err = max(np.abs(fit.receptance(s / 1j) - f).max(),
                  np.abs(fit.receptance(sc / 1j) - f_chk).max())
        stable = bool(np.all(poles.real < 0))
        stall = 0 if err < 0.9 * best[0] else stall + 1
        if err < best[0] and stable:
            best = (err, poles, res)
        if best[0] <= target or stall >= _STALL:
            break
    return best


@functools.lru_cache(maxsize=32)
def _offset_size(params: TrackParams, v: float, xi: float, tol: float, a_ref: float):
    """The fit's samples, alpha on them (read-only), the coupling's size sup|alpha|/alpha(0; v)
    and the pole pairs it starts from (about one per phase turn over the band); kept, as
    :func:`check_offsets` and the fit that follows it sample the same offsets."""
    om_b, Om, chk = _samples(params, v, xi, tol, a_ref)
    f, f_chk = alpha_offset(params, v, xi, Om), alpha_offset(params, v, xi, chk)
    Om, chk, f, f_chk = (frozen(x) for x in (Om, chk, f, f_chk))
    sup = float(max(np.abs(f).max(), np.abs(f_chk).max()) / a_ref)
    turns = abs(xi) * math.sqrt(_EXTEND * om_b / math.sqrt(params.EI / params.rho)) / (2 * math.pi)
    return om_b, Om, chk, f, f_chk, sup, max(_N_LOG, int(turns))


def _too_far(xi: float, pairs: int, max_pairs: int, tol: float, sup: float) -> str:
    return (f"coupling at `xi` = {xi} m: ~{pairs} pole pairs needed (> max_pairs = {max_pairs}) for "
            f"`tol` = {tol}; its size sup|alpha| = {sup:.3g} alpha(0): use tol above that to drop it")


def check_offsets(params: TrackParams, v: float, trailing, coupling_tol: float = DEFAULT_COUPLING_TOL,
                  max_pairs: int = _MAX_PAIRS) -> None:
    """Refuse (``ValueError``) contacts whose couplings could be neither fitted within
    ``max_pairs`` nor dropped at ``coupling_tol``, before any fit is made (tens of ms per
    offset; a set of contacts that passed is remembered, as the fits are: the host and each
    FMU instance check the same contacts)."""
    v = check_speed(params, v)
    a = check_trailing(trailing)
    _check_offsets(params, v, tuple(a.tolist()), float(coupling_tol), int(max_pairs))


@functools.lru_cache(maxsize=64)
def _check_offsets(params: TrackParams, v: float, trailing: tuple[float, ...], coupling_tol: float,
                   max_pairs: int) -> None:
    a = np.asarray(trailing)
    a_ref = alpha0(params, v)
    for xi in sorted({float(aj - ai) for ai in a for aj in a} - {0.0}, key=abs):
        *_, sup, pairs = _offset_size(params, v, xi, coupling_tol, a_ref)
        if sup > coupling_tol and pairs > max_pairs:
            raise ValueError(_too_far(xi, pairs, max_pairs, coupling_tol, sup))


@functools.lru_cache(maxsize=64)
def fit_offset_receptance(
    params: TrackParams, v: float, xi: float, tol: float = DEFAULT_COUPLING_TOL,
    max_pairs: int = _MAX_PAIRS,
) -> OffsetFit:
    """Stable rational fit of alpha(Omega; v, xi) with max error <= tol * alpha(0; v), or a
    dropped coupling if |alpha(Omega; v, xi)| <= tol * alpha(0; v) on the band (module
    docstring).  xi = 0 is :func:`track_model.realisation.fit_receptance`.  Pole pairs start at
    the number of phase turns plus 8 and grow by 4; the first relocation pass within tol is kept
    (cached per arguments)."""
    v = check_speed(params, v)
    if params.c <= 0:
        raise ValueError("`c` must be > 0 N.s/m^2 for the dynamic realisation, got 0")
    if not (0 < tol < 0.1):
        raise ValueError(f"`tol` must be in (0, 0.1) (relative to alpha(0; v)), got {tol!r}")
    xi, a_ref = float(xi), alpha0(params, v)
    if xi == 0.0:
        f0 = fit_receptance(params, v, tol)
        sup0 = np.abs(alpha_offset(params, v, 0.0, _band(params, v, tol, a_ref)[1])).max() / a_ref
        return OffsetFit(f0.poles, f0.residues, f0.mult, xi=0.0, static=a_ref, alpha_ref=a_ref,
                         alpha_error=f0.alpha_error, sup_alpha=float(sup0), omega_max=f0.omega_max)
    om_b, Om, chk, f, f_chk, sup, start = _offset_size(params, v, xi, tol, a_ref)
    static = float(deflection_line(params, v, xi))
    if sup <= tol:
        empty = frozen(np.zeros(0, complex))
        return OffsetFit(empty, empty, frozen(np.zeros(0)), xi=xi, static=static, alpha_ref=a_ref,
                         alpha_error=sup, sup_alpha=sup, omega_max=om_b)
    if start > max_pairs:
        raise ValueError(_too_far(xi, start, max_pairs, tol, sup))
    gamma, best = params.c / (2.0 * params.rho), (math.inf, None, None)
    first = min(start + _MARGIN, max_pairs)
    for n_pairs in range(first, min(max_pairs, first + _N_STEP * (_MAX_ATTEMPTS - 1)) + 1, _N_STEP):
        att = _vf_attempt(1j * Om, f, chk, f_chk, n_pairs, _EXTEND * om_b, static, gamma, tol * a_ref)
        best = min(best, att, key=lambda b: b[0])
        if best[0] <= tol * a_ref:
            p, r = best[1], best[2]
            return OffsetFit(frozen(p), frozen(r), frozen(np.where(p.imag > 0, 2.0, 1.0)), xi=xi,
                             static=static, alpha_ref=a_ref, alpha_error=float(best[0] / a_ref),
                             sup_alpha=sup, omega_max=om_b)
    raise ValueError(f"vector fit at `xi` = {xi} m did not reach `tol` = {tol} with up to "
                     f"{n_pairs} pole pairs (best {best[0] / a_ref:.3g})")


# -- responses -------------------------------------------------------------------------------
def _check_loads(P, n: int, name: str = "P") -> np.ndarray:
    x = np.asarray(P, dtype=float)
    if x.shape != (n,) or not math.isfinite(x.sum()):  # a NaN or inf anywhere reaches the sum
        raise ValueError(f"`{name}` must be {n} finite contact forces in N, got {P!r}")
    return x


@dataclass(frozen=True, eq=False)
class QuasiStaticMultiResponse:
    """u = A P [m] (Eq. 5 for several contacts); no memory, compliance A [m/N]."""

    A: np.ndarray

    @property
    def n_contacts(self) -> int:
        return self.A.shape[0]

    def initial(self, P) -> None:
        _check_loads(P, self.n_contacts)

    def deflections(self, state: None, P) -> np.ndarray:
        return self.A @ _check_loads(P, self.n_contacts)

    def advance(self, state: None, P_start, P_end, h: float) -> None:
        return None

    def instantaneous_compliance(self) -> np.ndarray:
        return self.A

    def step_compliance(self, h: float) -> np.ndarray:
        """d u(t+h) / d P_end [m/N]."""
        return self.A


class StepEnd:
    """The modal state at the end of a step, E x + G0 P_start + G1 P_end, kept as the free part
    and P_end until it is read (:meth:`array`): a master that evaluates one step with many P_end
    accepts only one of them.  A value: nothing changes it once made."""

    __slots__ = ("P_end", "_G1", "_free", "_src", "_x")

    def __init__(self, free: np.ndarray, G1: np.ndarray, src: np.ndarray, P_end: tuple[float, ...]) -> None:
        self._free, self._G1, self._src, self.P_end = free, G1, src, P_end
        self._x: np.ndarray | None = None

    def array(self) -> np.ndarray:
        """The float64 state :meth:`DynamicMultiResponse.advance` gives, bit for bit."""
        x = self._x
        if x is None:
            x = self._x = (self._free + self._G1 * np.array(self.P_end)[self._src]).view(np.float64)
        return x

    def __reduce__(self):  # pickled (an FMU state) as the array it stands for
        return (np.array, (self.array(),))


def _modes(state: "np.ndarray | StepEnd") -> np.ndarray:
    return state.array() if isinstance(state, StepEnd) else state


@dataclass(frozen=True, eq=False)
class DynamicMultiResponse:
    """Dynamic u_i = sum_j h(xi_i - xi_j) * P_j from per-offset fits (module docstring).

    couplings  ((i, j, OffsetFit), ...) kept; dropped: ((i, j, xi, bound), ...) neglected
    pairs with bound = sup|alpha(Omega; v, xi)| / alpha(0; v).  State: float64 view of the
    complex modal states of all kept pairs, constant in size.  ``preload=True`` starts from the
    steady state under P applied forever (u = A P); otherwise from rest (u = 0).
    """

    n_contacts: int
    couplings: tuple
    dropped: tuple = ()
    preload: bool = False
    _steps: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    _last: list = field(default_factory=lambda: [None], init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        fits = [c[2] for c in self.couplings]

        def cat(g: Callable) -> np.ndarray:  # one array over the kept pairs' modes
            return np.concatenate([g(f) for f in fits]) if fits else np.zeros(0)

        object.__setattr__(self, "poles", cat(lambda f: f.poles).astype(complex))
        object.__setattr__(self, "weights", cat(lambda f: f.mult * f.residues).astype(complex))
        src = [np.full(c[2].poles.size, c[1]) for c in self.couplings]
        dst = [np.full(c[2].poles.size, c[0]) for c in self.couplings]
        object.__setattr__(self, "src", np.concatenate(src).astype(int) if fits else np.zeros(0, int))
        object.__setattr__(self, "dst", np.concatenate(dst).astype(int) if fits else np.zeros(0, int))

    @property
    def n_states(self) -> int:
        return 2 * self.poles.size

    def step_coefficients(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(E, G0, G1): x(t+h) = E x + G0 P_src(t) + G1 P_src(t+h) (:func:`foh_coefficients`;
        the cache also keeps :meth:`step_compliance`'s lists)."""
        return foh_coefficients(self.poles, h, self._steps)

    def initial(self, P) -> np.ndarray:
        P = _check_loads(P, self.n_contacts)
        x = -P[self.src] / self.poles if self.preload else np.zeros_like(self.poles)
        return x.view(np.float64).copy()

    def deflections(self, state, P) -> np.ndarray:
        x = _modes(state).view(np.complex128)
        return np.bincount(self.dst, (self.weights * x).real, minlength=self.n_contacts)

    def advance(self, state, P_start, P_end, h: float) -> np.ndarray:
        G1 = self.step_coefficients(h)[2]
        free = self._free_part(state, P_start, h)[0]
        P1 = _check_loads(P_end, self.n_contacts, "P_end")
        x = free + G1 * P1[self.src]  # = E x + G0 P_start + G1 P_end, the same operations
        return x.view(np.float64)

    def step(self, state, P_start, P_end, h: float) -> tuple[StepEnd, list[float]]:
        """:meth:`advance` and the :meth:`deflections` there together, for a master that
        evaluates one step with many P_end: u = u_free + C P_end [m] (C = :meth:`step_compliance`,
        u_free the deflections of the free part, both kept for the step), a product of n x n
        floats, and the state a :class:`StepEnd`, made only when it is read.  The state is the
        one :meth:`advance` gives, bit for bit; u equals its deflections to rounding."""
        n = self.n_contacts
        if type(P_end) is tuple and len(P_end) == n and math.isfinite(sum(P_end)):  # _check_loads' test
            P1 = P_end
        else:
            P1 = tuple(_check_loads(P_end, n, "P_end").tolist())
        free, u_free = self._free_part(state, P_start, h)
        u = []
        for uf, row in zip(u_free, self._compliance(h)):
            acc = uf
            for c, p in zip(row, P1):
                acc += c * p
            u.append(acc)
        return StepEnd(free, self.step_coefficients(h)[2], self.src, P1), u

    def _compliance(self, h: float) -> list[list[float]]:
        key = ("C", float(h))
        C = self._steps.get(key)
        if C is None:
            C = self._steps[key] = self.step_compliance(h).tolist()
        return C

    def _free_part(self, state, P_start, h: float) -> tuple[np.ndarray, list[float]]:
        """E x + G0 P_start[src], the part of a step that P_end does not change, and its
        deflections [m].  A master evaluates one step with many P_end; the part is kept for
        the last (state, P_start) objects and h (states are values, never changed in place)."""
        last = self._last[0]
        if last is not None and last[0] is state and last[1] is P_start and last[2] == h:
            return last[3]
        E, G0, _ = self.step_coefficients(h)
        P0 = _check_loads(P_start, self.n_contacts, "P_start")
        free = E * _modes(state).view(np.complex128) + G0 * P0[self.src]
        u_free = np.bincount(self.dst, (self.weights * free).real, minlength=self.n_contacts).tolist()
        self._last[0] = (state, P_start, h, (free, u_free))
        return free, u_free

    def instantaneous_compliance(self) -> np.ndarray:
        """Zero [m/N]: h(xi, 0) = 0 for every offset (sum r = 0 in every fit)."""
        return np.zeros((self.n_contacts, self.n_contacts))

    def step_compliance(self, h: float) -> np.ndarray:
        """d u(t+h) / d P_end [m/N] for a step h [s] (first-order hold): the matrix a coupling
        solver iterates against; -> 0 like h^{3/2} on the diagonal."""
        G1 = self.step_coefficients(h)[2]
        out = np.zeros((self.n_contacts, self.n_contacts))
        np.add.at(out, (self.dst, self.src), (self.weights * G1).real)
        return out


def quasi_static_multi_response(params: TrackParams, v: float, trailing) -> QuasiStaticMultiResponse:
    """u = A(v) P for contacts a_i [m] behind contact 1."""
    A = receptance_matrix(params, v, trailing)
    A.flags.writeable = False
    return QuasiStaticMultiResponse(A)


def dynamic_multi_response(
    params: TrackParams, v: float, trailing, *, preload: bool = False, tol: float = DEFAULT_TOL,
    coupling_tol: float = DEFAULT_COUPLING_TOL, fit: Callable[..., OffsetFit] | None = None,
) -> DynamicMultiResponse:
    """Dynamic response for contacts a_i [m] behind contact 1: self term fitted to ``tol``,
    each distinct offset xi_i - xi_j = a_j - a_i != 0 to ``coupling_tol`` (cached fits).
    ``fit(params, v, xi, tol)`` replaces :func:`fit_offset_receptance` (e.g. a cache of fits
    kept on disk: the far offsets of a car take tens of seconds)."""
    fit = fit_offset_receptance if fit is None else fit
    v = check_speed(params, v)
    a = check_trailing(trailing)
    kept, dropped = [], []
    for i in range(a.size):
        for j in range(a.size):
            xi = float(a[j] - a[i])  # xi_i - xi_j with xi = -a
            f = fit(params, v, xi, float(tol if xi == 0.0 else coupling_tol))
            if f.dropped:
                dropped.append((i, j, xi, f.sup_alpha))
            else:
                kept.append((i, j, f))
    return DynamicMultiResponse(a.size, tuple(kept), tuple(dropped), bool(preload))
