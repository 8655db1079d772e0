"""Moving loads on the discretely supported track, in the fixed frame: constant cost per step, no ends.

The ring's complex modes (:mod:`.modal`) are driven by the contact forces at the moving contact
points x_i(t) = x0 + v t - a_i (x measured from a sleeper; contact 1 leads, a_i >= 0 behind it):

    y_k' = lambda_k y_k + f_k(t),  f_k = sum_i conj(p_k(x_i)) in_k(s_i) P_i,
    w(x_i) = (1/N) sum_k weight_k Re(p_k(x_i) out_k(s_i) y_k) + R(s_i) P_i,

s_i the position in its bay, p_k the Bloch phase of its bay, R the residual flexibility of the
modes left out (quasi-static).  R's coupling between contacts is left out: 6e-5 of the cross
deflection 2.5 m apart at the defaults (docs/discrete-track.md).
Over a step f_k is taken linear between its values at the step's ends (the forces linear in time,
first-order hold; the shapes at the start and end positions) and the modes are advanced exactly
for it (:func:`track_model.pole_residue.foh_coefficients`): second order, exact for any
lambda h in the homogeneous part (no numerical damping, so parametric instability is not hidden).
The cost per step is that of the K modes, whatever the run's length.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..pole_residue import foh_coefficients
from .cell import _clamped, _coefficients
from .modal import RingModes


@dataclass(frozen=True, eq=False)
class DiscreteMovingResponse:
    """Rail deflections under contacts moving at v [m/s] over the ring of :class:`RingModes`.

    x0: contact 1's position at t = 0 [m] past a sleeper (0: above a sleeper, d/2: mid-span);
    trailing: a_i [m], contact i at x0 + v t - a_i; preload: start from the static equilibrium
    under the initial forces (else from rest).  State: float64 view of complex [x, y_1..y_K],
    x the position of contact 1 [m] (never changed in place).
    """

    modes: RingModes
    v: float
    x0: float = 0.0
    trailing: tuple[float, ...] = (0.0,)
    preload: bool = True
    _steps: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.v) and self.v >= 0.0):
            raise ValueError(f"`v` must be finite and >= 0 m/s, got {self.v!r}")
        if not math.isfinite(self.x0):
            raise ValueError(f"`x0` must be a finite position in m, got {self.x0!r}")
        trailing = tuple(float(a) for a in self.trailing)
        if not trailing or not all(math.isfinite(a) and a >= 0.0 for a in trailing):
            raise ValueError(f"`trailing` must be offsets >= 0 m behind contact 1, got {self.trailing!r}")
        object.__setattr__(self, "trailing", trailing)
        m = self.modes
        set_ = object.__setattr__
        set_(self, "_roots", np.exp(2j * math.pi * np.arange(m.n_bays) / m.n_bays))
        set_(self, "_js", np.arange(m.bloch.max() + 1, dtype=np.int64))
        set_(self, "_hinv", _coefficients(m.params, m.cell.h))
        # per element (4, 2K) float64 views of the complex coefficients: N @ them is a real product
        set_(self, "_inp", np.ascontiguousarray(m.inp).view(np.float64))
        set_(self, "_out", np.ascontiguousarray(m.out * (m.weight / m.n_bays)).view(np.float64))
        set_(self, "_shear", m.params.EI * m.params.shear_flexibility)
        set_(self, "_last", {})  # the shapes at the last two positions asked (a step's start and end)
        set_(self, "_base", [None])  # the last step's part that does not depend on P_end (trials reuse it)
        set_(self, "_bays", {})  # the Bloch phases of the bays the contacts were last in

    @property
    def n_contacts(self) -> int:
        return len(self.trailing)

    @property
    def n_states(self) -> int:
        return 2 * (1 + self.modes.lam.size)

    def _shapes(self, x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per contact with contact 1 at x [m]: the input conj(p) in_k (n, K), the output
        (weight/N) p out_k (n, K) and R(s_i) (n,) [m/N]; kept for the last two x (a step's
        start and end: the iterations of a step and the next step reuse them)."""
        last = self._last.get(x)
        if last is not None:
            return last
        m = self.modes
        d, h, n_el = m.params.d, m.cell.h, m.cell.n_el
        inp = np.empty((self.n_contacts, m.lam.size), dtype=complex)
        out = np.empty_like(inp)
        R = np.empty(self.n_contacts)
        for i, a in enumerate(self.trailing):
            X = x - a
            bay = math.floor(X / d)
            s = X - bay * d
            e = min(int(s / h), n_el - 1)
            xi = s - e * h
            N = np.array([1.0, xi, xi * xi, xi**3]) @ self._hinv
            p, p_conj = self._phases(bay)
            inp[i] = p_conj * (N @ self._inp[e]).view(np.complex128)
            out[i] = p * (N @ self._out[e]).view(np.complex128)
            R[i] = N @ m.residual[e] @ N + _clamped(m.params.EI, self._shear, h, xi)
        if len(self._last) >= 2:
            del self._last[next(iter(self._last))]  # the oldest
        self._last[x] = (inp, out, R)
        return inp, out, R

    def _phases(self, bay: int) -> tuple[np.ndarray, np.ndarray]:
        """The Bloch phases exp(i q_k m d) of bay m and their conjugates (K,); kept for the
        last few bays (a contact stays in a bay for many steps)."""
        cache = self._bays
        got = cache.get(bay)
        if got is None:
            m = self.modes
            p = self._roots[(self._js * bay) % m.n_bays][m.bloch]
            if len(cache) >= 2 * self.n_contacts + 2:
                cache.clear()
            got = cache[bay] = (p, np.conj(p))
        return got

    def _loads(self, P, name: str = "P") -> tuple[float, ...]:  # noqa: ANN001
        """The forces [N] as a tuple of n_contacts finite floats (a float for one contact)."""
        if self.n_contacts == 1 and isinstance(P, (float, int)) and math.isfinite(P):
            return (float(P),)  # the common case, without numpy's overhead
        values = np.atleast_1d(np.asarray(P, dtype=float))
        if values.shape != (self.n_contacts,) or not np.all(np.isfinite(values)):
            raise ValueError(f"`{name}` must be {self.n_contacts} finite force(s) in N, got {P!r}")
        return tuple(values.tolist())

    @staticmethod
    def _force(P: tuple[float, ...], inp: np.ndarray) -> np.ndarray:
        """sum_i P_i in_i (K,): the modes' forcing."""
        f = P[0] * inp[0]
        for i in range(1, len(P)):
            f += P[i] * inp[i]
        return f

    def initial(self, P) -> np.ndarray:  # noqa: ANN001
        """The state at t = 0: static equilibrium under P [N] at x0 (preload) or rest."""
        P = self._loads(P)
        y = np.zeros(self.modes.lam.size, dtype=complex)
        if self.preload:
            inp, _, _ = self._shapes(self.x0)
            y = -self._force(P, inp) / self.modes.lam
        return np.r_[complex(self.x0), y].view(np.float64)

    def deflections(self, r: np.ndarray, P) -> np.ndarray:  # noqa: ANN001
        """w_i [m] under each contact for state r and the current forces P [N]."""
        z = r.view(np.complex128)
        _, out, R = self._shapes(z[0].real)
        return (out @ z[1:]).real + R * np.array(self._loads(P))

    def deflection(self, r: np.ndarray, P) -> float:  # noqa: ANN001
        """w [m] under contact 1 (the RailResponse protocol, one contact)."""
        return float(self.deflections(r, P)[0])

    def advance(self, r: np.ndarray, P_start, P_end, h: float) -> np.ndarray:  # noqa: ANN001
        """The state h [s] later, the forces linear from P_start to P_end [N].  The state is
        affine in P_end: the part that is not (e^{lambda h} y + G0 f(P_start)) is kept for the
        last (r, P_start, h), so a master's trials of P_end for one step cost one forcing each."""
        start = self._loads(P_start, "P_start")
        memo = self._base[0]
        if memo is not None and memo[0] is r and memo[1] == start and memo[2] == h:
            base = memo[3]
        else:
            z = r.view(np.complex128)
            x = z[0].real
            E, G0, _ = foh_coefficients(self.modes.lam, h, self._steps)
            f0 = self._force(start, self._shapes(x)[0])
            base = np.empty_like(z)
            base[0] = x + self.v * h
            np.multiply(E, z[1:], out=base[1:])
            f0 *= G0
            base[1:] += f0
            self._base[0] = (r, start, h, base)  # r is never changed in place: its identity is its value
        G1 = foh_coefficients(self.modes.lam, h, self._steps)[2]
        f1 = self._force(self._loads(P_end, "P_end"), self._shapes(base[0].real)[0])
        new = base.copy()
        f1 *= G1
        new[1:] += f1
        return new.view(np.float64)

    def step_compliance(self, r: np.ndarray, h: float) -> np.ndarray:
        """d w_i(t + h) / d P_end_j [m/N] (n, n) for a step of h [s] from state r: what a contact
        solve iterates against (w at the step end is affine in P_end)."""
        G1 = foh_coefficients(self.modes.lam, h, self._steps)[2]
        inp, out, R = self._shapes(r.view(np.complex128)[0].real + self.v * h)
        return (out @ (G1[:, None] * inp.T)).real + np.diag(R)

    def gauges(self, r: np.ndarray, x_obs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
        """At fixed positions x_obs [m] (from the sleeper at x = 0): the rail deflection [m], the
        bending moment EI theta' [N m] and the force through the pad of the nearest sleeper
        (positive in compression) [N], from the retained modes.  The residual flexibility is
        left out: it matters only within about an element of a contact."""
        m = self.modes
        d, h, n_el = m.params.d, m.cell.h, m.cell.n_el
        z = r.view(np.complex128)[1:] * (m.weight / m.n_bays)
        x_obs = np.atleast_1d(np.asarray(x_obs, dtype=float))
        curvature = np.array([0.0, 0.0, 2.0, 0.0])
        w, moment, pad = (np.empty(x_obs.size) for _ in range(3))
        pad_modal = (m.params.k_p + m.params.c_p * m.lam) * (m.out[0, 0] - m.sleeper)
        for i, x in enumerate(x_obs):
            bay = math.floor(x / d)
            s = x - bay * d
            e = min(int(s / h), n_el - 1)
            xi = s - e * h
            coef = self._phases(bay)[0] * z
            w[i] = (np.array([1.0, xi, xi * xi, xi**3]) @ self._hinv @ m.out[e] @ coef).real
            curvature[3] = 6.0 * xi
            moment[i] = m.params.EI * (curvature @ self._hinv @ m.out[e] @ coef).real
            nearest = round(x / d)
            pad[i] = (pad_modal @ (self._phases(nearest)[0] * z)).real
        return w, moment, pad

    def bay_positions(self, r: np.ndarray) -> np.ndarray:
        """Each contact's position in its bay [m], 0 <= s < d (0: above a sleeper)."""
        return bay_positions(self.modes.params.d, r.view(np.complex128)[0].real, self.trailing)


def bay_positions(d: float, x, trailing: tuple[float, ...]) -> np.ndarray:  # noqa: ANN001
    """Contact i's position in its bay [m], 0 <= s < d (0: above a sleeper), with contact 1 at
    x [m] (a scalar or an array: the result gets a leading axis of the contacts)."""
    X = np.asarray(x, dtype=float)[None] - np.asarray(trailing, dtype=float).reshape((-1,) + (1,) * np.ndim(x))
    return np.mod(X, d)
