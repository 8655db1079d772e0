"""The one-wheel vehicle of B cases at once: Newmark's rule as stacked matrices and the
implicit contact solve vectorised over the case axis.

Every operation is the single-case operation of :mod:`vehicle_model.newmark` and
:mod:`vehicle_model.contact` applied elementwise in the same order (the prediction
X_pred = t0 + T X0 as one matrix-vector product per case; the contact laws are their one
definition in :mod:`vehicle_model.contact_laws`, on arrays), so a case of a batch gets the
same floating-point numbers as the case run alone.  Arrays come from ``xp`` (numpy by
default; any numpy-compatible module, e.g. CuPy).
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Sequence

import numpy as np

from .contact_laws import LAWS, LawDefinition
from .newmark import NewmarkStepper
from .params import ContactParams


class BatchNewmark:
    """The per-step matrices of B one-wheel vehicles (each factorised once, for one h):
    [x1; v1; a1] = t0 + T [x0; v0; a0] - sv P1, and the wheel displacement
    x1_w = x_pred_w - s P1.

    T (B, 3N, 3N), t0 (B, 3N), sv (B, 3N), s (B,), wheel (B,) int: the wheel DOF.  The
    prediction and the states are written into buffers allocated once.
    """

    def __init__(self, T: Any, t0: Any, sv: Any, s: Any, wheel: Any, xp: Any = np) -> None:
        self.T, self.t0, self.sv, self.s, self.wheel, self.xp = T, t0, sv, s, wheel, xp
        B, m = t0.shape
        self._rows = xp.arange(B)
        self._mm = xp.zeros((B, m, 1))
        self._pred = xp.zeros((B, m))
        self._states = [xp.zeros((B, m)), xp.zeros((B, m))]

    @classmethod
    def from_steppers(cls, steppers: Sequence[NewmarkStepper], h: float, xp: Any = np) -> "BatchNewmark":
        n = {st.vehicle.n for st in steppers}
        if len(n) != 1:
            raise ValueError(f"a batch needs vehicles of one size, got {sorted(n)} degrees of freedom")
        if any(st.vehicle.n_contacts != 1 or st.extra is not None for st in steppers):
            raise ValueError("a batch takes vehicles with one wheel and no external load")
        parts = [st._factor(h) for st in steppers]
        T = np.stack([p[0] for p in parts])
        t0 = np.stack([p[1] for p in parts])
        sv = np.stack([p[2] for p in parts])
        s = np.array([p[3] for p in parts])
        wheel = np.array([st.vehicle.wheel for st in steppers], dtype=np.intp)
        a = xp.asarray
        return cls(a(T), a(t0), a(sv), a(s), a(wheel), xp)

    @property
    def B(self) -> int:
        return self.T.shape[0]

    @property
    def n_dofs(self) -> int:
        return self.T.shape[1] // 3

    def predict(self, X: Any) -> Any:
        """X_pred = t0 + T X for states X (B, 3N): the step without the contact force (a
        buffer, valid until the next prediction)."""
        xp = self.xp
        xp.matmul(self.T, X[:, :, None], out=self._mm)
        return xp.add(self.t0, self._mm[:, :, 0], out=self._pred)

    def wheel_of(self, X: Any) -> Any:
        """The wheel displacement of each case's state vector [m]."""
        return X[self._rows, self.wheel]

    def finish(self, X_pred: Any, P: Any, X: Any) -> Any:
        """The states at the step end, X_pred - sv P (a buffer other than the states ``X``)."""
        xp = self.xp
        out = self._states[1] if X is self._states[0] else self._states[0]
        xp.multiply(self.sv, P[:, None], out=out)
        return xp.subtract(X_pred, out, out=out)


class Constants:
    """Every contact constant of :class:`~vehicle_model.params.ContactParams` (C_H, k_c, ...)
    as an array over the cases: the ``c`` of the laws' formulas (:mod:`vehicle_model.contact_laws`)."""

    def __init__(self, contacts: Sequence[ContactParams], xp: Any = np) -> None:
        self.arrays = {name: xp.asarray(np.array([getattr(c, name) for c in contacts], float)) for name in _CONSTANTS}

    def take(self, idx: Any) -> "_Taken":
        """The constants of the cases ``idx`` (a slice or an index or mask array)."""
        return _Taken(self.arrays, idx)


class _Taken:
    """The constants of some cases, each array indexed when a formula first reads it."""

    def __init__(self, arrays: dict[str, Any], idx: Any) -> None:
        self._arrays, self._idx = arrays, idx

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        value = self._arrays[name][self._idx]
        setattr(self, name, value)
        return value


#: The names of the contact constants (every field of ContactParams but the law).
_CONSTANTS = tuple(f.name for f in fields(ContactParams) if f.name != "law")


class BatchContact:
    """The contact law of each case: ``law`` (B,) the codes of its law
    (:attr:`~vehicle_model.contact_laws.LawDefinition.code`), its constants
    (:class:`Constants`), and the wheel's compliance of the step s [m/N] (B,)."""

    #: Below this many cases of an iterative law in one solve, each is solved on its own (plain floats).
    SCALAR_BELOW = 24

    def __init__(self, contacts: Sequence[ContactParams], s: Any, xp: Any = np) -> None:
        self.contacts, self.xp = tuple(contacts), xp
        law = np.array([LAWS[c.law].code for c in contacts], dtype=np.int8)
        self._s_host = np.asarray(to_host(xp, s), float)
        self.law, self.constants = xp.asarray(law), Constants(contacts, xp)
        self.s = xp.asarray(self._s_host)
        self._laws = [d for d in LAWS.values() if bool((law == d.code).any())]  # those of the batch
        self._single = self._laws[0] if len(self._laws) == 1 else None

    def _cases(self, idx: Any) -> Any:
        return self.xp.arange(self.law.size)[idx]

    def solve(self, d: Any, idx: Any) -> Any:
        """P [N] = law(d - s P) of the cases ``idx`` (:func:`vehicle_model.contact.solve_implicit_contact`):
        d = x_pred_w - u_rail [m]."""
        if self._single is not None:
            return self._solve(self._single, d, idx)
        xp = self.xp
        codes, c, s, cases = self.law[idx], self.constants.take(idx), self.s[idx], None
        P = xp.zeros(d.shape)
        for law in self._laws:
            mine = codes == law.code
            if law.closed_form and not law.unilateral:  # a formula for every case, then pick
                P = xp.where(mine, law.implicit_array(c, d, s, xp), P)
            elif bool(mine.any()):
                cases = self._cases(idx) if cases is None else cases
                P[mine] = self._solve(law, d[mine], cases[mine])
        return P

    def _solve(self, law: LawDefinition, d: Any, idx: Any) -> Any:
        """One law's solve for its cases ``idx``; a unilateral law's force is 0 where d <= 0."""
        if not law.unilateral:
            return self._on(law, d, idx)
        on = d > 0.0
        if bool(on.all()):
            return self._on(law, d, idx)
        P = self.xp.zeros(d.shape)
        if bool(on.any()):
            P[on] = self._on(law, d[on], self._cases(idx)[on])
        return P

    def _on(self, law: LawDefinition, d: Any, idx: Any) -> Any:
        xp = self.xp
        if not law.closed_form and d.size < self.SCALAR_BELOW:
            cases = np.arange(self.law.size)[idx] if isinstance(idx, slice) else np.asarray(to_host(xp, idx))
            dh = np.asarray(to_host(xp, d))
            out = [law.implicit(self.contacts[i], float(di), float(self._s_host[i])) for i, di in zip(cases, dh)]
            return xp.asarray(np.array(out, float))
        return law.implicit_array(self.constants.take(idx), d, self.s[idx], xp)

    def force(self, xi: Any, idx: Any) -> Any:
        """P(xi) [N] (:func:`vehicle_model.contact.contact_force`); 0 for permanent contact
        (its rest state starts on the rail with P = 0)."""
        xp = self.xp
        codes, c = self.law[idx], self.constants.take(idx)
        P = xp.zeros(xi.shape)
        for law in self._laws:
            if not law.has_force:
                continue
            if law.unilateral:
                on = xi > 0.0
                value = xp.where(on, law.force(c, xp.where(on, xi, 0.0), xp), 0.0)
            else:
                value = law.force(c, xi, xp)
            P = value if law is self._single else xp.where(codes == law.code, value, P)
        return P


def to_host(xp: Any, a: Any) -> Any:
    """``a`` in host memory: a numpy copy of a CuPy array (``xp`` its module), anything else as
    it is (the one definition: the batch engine of wheelrail.cosim.batch uses it too)."""
    return a.get() if xp is not np and hasattr(a, "get") else a
