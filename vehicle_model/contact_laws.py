"""The wheel–rail contact laws, each defined once (paper Eqs. 7, 16–17).

A law is a :class:`ContactLaw` member and the :class:`LawDefinition` registered for it in
:data:`LAWS`: its force P(xi) [N], its derivative dP/dxi [N/m], its inverse xi(P) [m], the
step's implicit solve P = P(d - s P), its row of the n-wheel Newton system and, for the
coupling's safeguard, a transform q(P) in which the law is linear in xi.  xi [m] is the
compression, positive in compression, and P [N] is positive in compression.

Every formula is written once for a plain float and for an array: it uses arithmetic and
``xp.sqrt``, ``xp`` being :mod:`math` for floats (the default) or numpy / CuPy for arrays.
The constants ``c`` are anything that has the law's constants as attributes: a
:class:`~vehicle_model.params.ContactParams` for one contact, arrays of them for a batch.
Callers apply a unilateral law's support (P = 0 for xi <= 0) themselves, with the law's
:attr:`~LawDefinition.unilateral` flag: the formulas hold where the wheel is on the rail.

Adding a law: a member of :class:`ContactLaw` and a :class:`LawDefinition` subclass here
(its new constants, if any, go into :class:`~vehicle_model.params.ContactParams`).
"""
from __future__ import annotations

import math
from enum import Enum
from typing import Any, ClassVar

#: Newton iterations on the Hertz cubic; monotone convergence needs far fewer.
MAX_NEWTON = 60
#: A Newton step on the Hertz cubic below this fraction of y is round-off: the root is found.
_STEP_RTOL = 1e-16
#: Where d a^2 < 1/2, sqrt(d) < (d/a)^(1/3) by a factor >= 2^(1/6) (~12 %), far beyond the
#: rounding of either, so the Newton start min(sqrt(d), (d/a)^(1/3)) skips the power there.
_NEAR = 0.5


class ContactLaw(str, Enum):
    """Wheel–rail contact law (its definition: :data:`LAWS`)."""

    PERMANENT = "permanent"  # Eq. 7: w1 = u_rail, tension allowed
    LINEAR = "linear"  # P = k_c * xi: bilateral linear spring (e.g. linearised Hertz, Fig. 5's k1)
    HERTZ = "hertz"  # Eq. 16: P = C_H * xi^(3/2) * H(xi)

    __str__ = str.__str__  # the value, as in f-strings and messages
    __format__ = str.__format__


class LawDefinition:
    """One contact law's formulas (floats with ``xp = math``, arrays with numpy / CuPy)."""

    member: ClassVar[ContactLaw]
    #: P = 0 for xi <= 0 (and for d <= 0 in the step's solve): the wheel can leave the rail
    unilateral: ClassVar[bool] = False
    #: False for a constraint (xi = 0), whose P is a reaction and not a function of xi
    has_force: ClassVar[bool] = True
    #: the step's solve is a formula; else an iteration, run on plain floats for few cases
    closed_form: ClassVar[bool] = True

    #: the law's integer code in arrays of laws: its place in :class:`ContactLaw`
    code: ClassVar[int]

    def __init_subclass__(cls) -> None:
        super().__init_subclass__()
        cls.code = list(ContactLaw).index(cls.member)

    def force(self, c: Any, xi: Any, xp: Any = math) -> Any:
        """P(xi) [N]."""
        raise NotImplementedError

    def slope(self, c: Any, xi: Any, xp: Any = math) -> Any:
        """dP/dxi [N/m]."""
        raise NotImplementedError

    def compression(self, c: Any, P: Any, xp: Any = math) -> Any:
        """xi(P) [m] carrying a static force P >= 0 [N]."""
        raise NotImplementedError

    def implicit(self, c: Any, d: Any, s: Any) -> Any:
        """P [N] with P = P(d - s P): the force at the end of an implicit step whose wheel
        compliance is s > 0 [m/N], d = w_pred - u_rail [m] (d > 0 for a unilateral law).
        Plain floats; a closed form also serves arrays (:meth:`implicit_array`)."""
        raise NotImplementedError

    def implicit_array(self, c: Any, d: Any, s: Any, xp: Any) -> Any:
        """:meth:`implicit` elementwise on arrays, the same operations."""
        return self.implicit(c, d, s)

    def affine(self, c: Any) -> tuple[float, float] | None:
        """(m, k) with m P = k xi if the law is affine (the n-wheel solve is then linear), else None."""
        return None

    def residual(self, c: Any, P: float, xi: float, s_ii: float) -> tuple[float, float, float]:
        """Wheel i's row of the n-wheel contact system (plain floats): its residual R [N] and
        dR/dP, dR/dxi.  A force law's R = P - P(xi) (a unilateral wheel off the rail: P)."""
        if self.unilateral and not xi > 0.0:
            return P, 1.0, 0.0
        return P - self.force(c, xi), 1.0, -self.slope(c, xi)


class Permanent(LawDefinition):
    """Eq. 7: the wheel stays on the rail, xi = 0; P is the constraint's reaction (tension allowed)."""

    member = ContactLaw.PERMANENT
    has_force = False

    def force(self, c: Any, xi: Any, xp: Any = math) -> Any:
        raise ValueError("permanent contact has no force law: P is the constraint reaction")

    def compression(self, c: Any, P: Any, xp: Any = math) -> Any:
        return 0.0

    def implicit(self, c: Any, d: Any, s: Any) -> Any:
        return d / s  # xi = d - s P = 0

    def affine(self, c: Any) -> tuple[float, float]:
        return 0.0, 1.0  # 0 = xi

    def residual(self, c: Any, P: float, xi: float, s_ii: float) -> tuple[float, float, float]:
        """The constraint xi = 0 divided by the wheel's compliance s_ii [m/N], so that its row
        compares with the force laws' rows in N."""
        return xi / s_ii, 0.0, 1.0 / s_ii


class Linear(LawDefinition):
    """P = k_c xi: a bilateral linear spring k_c [N/m] (tension allowed)."""

    member = ContactLaw.LINEAR

    def force(self, c: Any, xi: Any, xp: Any = math) -> Any:
        return c.k_c * xi

    def slope(self, c: Any, xi: Any, xp: Any = math) -> Any:
        return c.k_c

    def compression(self, c: Any, P: Any, xp: Any = math) -> Any:
        return P / c.k_c

    def implicit(self, c: Any, d: Any, s: Any) -> Any:
        return c.k_c * d / (1.0 + c.k_c * s)

    def affine(self, c: Any) -> tuple[float, float]:
        return 1.0, c.k_c  # P = k_c xi


class Hertz(LawDefinition):
    """Eq. 16: P = C_H xi^1.5 for xi > 0, 0 off the rail; C_H [N/m^1.5]."""

    member = ContactLaw.HERTZ
    unilateral = True
    closed_form = False
    #: the exponent of Eq. 16
    EXPONENT = 1.5
    #: A steep bound of dq/du [N^(2/3)/m] for a wheel's q = P^(2/3) against its rail
    #: displacement u: -C_H^(2/3) for C_H = 1e12 N/m^1.5, ten times Table 1's (whose
    #: -2.1e7 it exceeds 4.7-fold); steeper is the safe side for the coupling's safeguard.
    Q_SLOPE_BOUND = -1e8

    def force(self, c: Any, xi: Any, xp: Any = math) -> Any:
        return c.C_H * xi * xp.sqrt(xi)  # xi^1.5 as xi sqrt(xi): a correctly rounded root, no power

    def slope(self, c: Any, xi: Any, xp: Any = math) -> Any:
        return self.EXPONENT * c.C_H * xp.sqrt(xi)

    def compression(self, c: Any, P: Any, xp: Any = math) -> Any:
        return (P / c.C_H) ** (1.0 / self.EXPONENT)

    def linearise(self, P: float) -> float:
        """q = P^(2/3) [N^(2/3)] of P >= 0: C_H^(2/3) xi, linear in the compression."""
        return P ** (1.0 / self.EXPONENT)

    def delinearise(self, q: float) -> float:
        """P [N] of q >= 0 (:meth:`linearise`'s inverse)."""
        return q ** self.EXPONENT

    def implicit(self, c: Any, d: float, s: float) -> float:
        """With y = sqrt(xi): a y^3 + y^2 - d = 0, a = s C_H, a unique root in (0, sqrt(d));
        Newton from an upper bound converges monotonically because the cubic is increasing
        and convex for y > 0."""
        a = s * c.C_H
        a3 = 3.0 * a
        y = math.sqrt(d)
        if d * a * a >= _NEAR:
            y = min(y, (d / a) ** (1.0 / 3.0))
        for _ in range(MAX_NEWTON):
            y_new, step = _cubic_newton(y, d, a, a3)
            if _settled(y, y_new, step):
                break
            y = y_new
        return c.C_H * y * y * y

    def implicit_array(self, c: Any, d: Any, s: Any, xp: Any) -> Any:
        """:meth:`implicit` for arrays d > 0: each case stops where it would alone."""
        a = s * c.C_H
        a3 = 3.0 * a
        y = xp.sqrt(d)
        near = d * a * a >= _NEAR
        if bool(near.any()):  # the power (the costliest operation here) only where it can matter
            y = xp.where(near, xp.minimum(y, (d / a) ** (1.0 / 3.0)), y)
        go = xp.ones(y.shape, dtype=bool)
        for _ in range(MAX_NEWTON):
            y_new, step = _cubic_newton(y, d, a, a3)
            go &= ~_settled(y, y_new, step)
            if not bool(go.any()):
                break
            y = xp.where(go, y_new, y)
        return c.C_H * y * y * y


def _cubic_newton(y: Any, d: Any, a: Any, a3: Any) -> tuple[Any, Any]:
    """One Newton step on f(y) = a y^3 + y^2 - d (a3 = 3 a): (y - step, step)."""
    f = (a * y + 1.0) * y * y - d
    step = f / (y * (a3 * y + 2.0))
    return y - step, step


def _settled(y: Any, y_new: Any, step: Any) -> Any:
    """The monotone Newton iteration has stopped decreasing y: the root (bool or bool array)."""
    return (y_new >= y) | (step <= _STEP_RTOL * y)


#: Every law's definition, by its member (every member has one: checked below).
LAWS: dict[ContactLaw, LawDefinition] = {law.member: law for law in (Permanent(), Linear(), Hertz())}
if set(LAWS) != set(ContactLaw):  # pragma: no cover - a law added without its definition
    raise ImportError(f"contact laws without a definition: {sorted(set(ContactLaw) - set(LAWS))}")
