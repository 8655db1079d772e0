"""The one-wheel vehicle of B cases at once: Newmark's rule as stacked matrices and the
implicit contact solve vectorised over the case axis.

Every operation is the single-case operation of :mod:`vehicle_model.newmark` and
:mod:`vehicle_model.contact` applied elementwise in the same order (the prediction
X_pred = t0 + T X0 as one matrix-vector product per case), so a case of a batch gets the
same floating-point numbers as the case run alone.  Arrays come from ``xp`` (numpy by
default; any numpy-compatible module, e.g. CuPy).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .contact import _MAX_NEWTON, solve_implicit_contact
from .newmark import NewmarkStepper
from .params import ContactLaw, ContactParams

#: Integer codes of the contact laws in :class:`BatchContact`.
LAW_CODES = {ContactLaw.PERMANENT: 0, ContactLaw.LINEAR: 1, ContactLaw.HERTZ: 2}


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


class BatchContact:
    """The contact law of each case: ``law`` (B,) codes of :data:`LAW_CODES`, C_H [N/m^1.5]
    and k_c [N/m] (B,), and the wheel's compliance of the step s [m/N] (B,)."""

    #: Below this many Hertz cases in one solve, each is solved on its own (plain floats).
    SCALAR_BELOW = 24

    def __init__(self, contacts: Sequence[ContactParams], s: Any, xp: Any = np) -> None:
        self.contacts, self.xp = tuple(contacts), xp
        law = np.array([LAW_CODES[c.law] for c in contacts], dtype=np.int8)
        C_H = np.array([c.C_H for c in contacts])
        self._s_host = np.asarray(s.get() if hasattr(s, "get") and xp is not np else s, float)
        self.law, self.C_H = xp.asarray(law), xp.asarray(C_H)
        self.k_c = xp.asarray(np.array([c.k_c for c in contacts]))
        self.s = xp.asarray(self._s_host)
        self.all_hertz = bool((law == 2).all())
        a = self._s_host * C_H  # the Hertz cubic's a = s C_H, as the scalar solve forms it
        self._a, self._a3 = xp.asarray(a), xp.asarray(3.0 * a)

    def solve(self, d: Any, idx: Any) -> Any:
        """P [N] = law(d - s P) of the cases ``idx`` (:func:`vehicle_model.contact.solve_implicit_contact`):
        d = x_pred_w - u_rail [m]."""
        xp = self.xp
        if self.all_hertz:
            P = xp.zeros(d.shape)
            hertz = d > 0.0
        else:
            law, s, k_c = self.law[idx], self.s[idx], self.k_c[idx]
            P = xp.where(law == 0, d / s, xp.where(law == 1, (k_c * d) / (1.0 + k_c * s), 0.0))
            hertz = (law == 2) & (d > 0.0)
        if bool(hertz.all()):
            return self._hertz(d, idx)
        if bool(hertz.any()):
            cases = xp.arange(self.law.size)[idx][hertz]
            P[hertz] = self._hertz(d[hertz], cases)
        return P

    def _hertz(self, d: Any, idx: Any) -> Any:
        xp = self.xp
        if d.size < self.SCALAR_BELOW:
            cases = np.arange(self.law.size)[idx] if isinstance(idx, slice) else np.asarray(_host(xp, idx))
            dh = np.asarray(_host(xp, d))
            out = [solve_implicit_contact(self.contacts[i], float(di), float(self._s_host[i])) for i, di in zip(cases, dh)]
            return xp.asarray(np.array(out, float))
        return _hertz(xp, d, self._a[idx], self._a3[idx], self.C_H[idx])

    def force(self, xi: Any, idx: Any) -> Any:
        """P(xi) [N] (:func:`vehicle_model.contact.contact_force`); 0 for permanent contact
        (its rest state starts on the rail with P = 0)."""
        xp = self.xp
        law, C_H, k_c = self.law[idx], self.C_H[idx], self.k_c[idx]
        pos = xp.where(xi > 0.0, xi, 0.0)
        hertz = xp.where(xi > 0.0, (C_H * xi) * xp.sqrt(pos), 0.0)
        return xp.where(law == 2, hertz, xp.where(law == 1, k_c * xi, 0.0))


def _hertz(xp: Any, d: Any, a: Any, a3: Any, C_H: Any) -> Any:
    """The Hertz branch of solve_implicit_contact for d > 0: Newton on a y^3 + y^2 = d,
    y = sqrt(xi), from min(sqrt(d), (d/a)^(1/3)); each case stops where it would alone
    (a = s C_H, a3 = 3 a)."""
    y = xp.sqrt(d)
    # min(sqrt(d), (d/a)^(1/3)) is sqrt(d) by a margin of >= 10 % where d a^2 < 1/2, far
    # beyond the rounding of either: the power (the costliest operation here) only elsewhere
    near = d * a * a >= 0.5
    if bool(near.any()):
        y = xp.where(near, xp.minimum(y, (d / a) ** (1.0 / 3.0)), y)
    go = xp.ones(y.shape, dtype=bool)
    for _ in range(_MAX_NEWTON):
        f = (a * y + 1.0) * y * y - d
        step = f / (y * (a3 * y + 2.0))
        y_new = y - step
        go &= ~((y_new >= y) | (step <= 1e-16 * y))
        if not bool(go.any()):
            break
        y = xp.where(go, y_new, y)
    return C_H * y * y * y


def _host(xp: Any, a: Any) -> Any:
    return a.get() if xp is not np and hasattr(a, "get") else a
