"""Vehicle and contact parameters (paper Fig. 2, Table 1, Eqs. 7, 16–17)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from .contact_laws import ContactLaw  # the laws' vocabulary and definitions: one home


def check_number(name: str, value: float, unit: str, low: float = 0.0, allow_low: bool = False) -> float:
    """Return ``float(value)`` if finite and > low (>= low if ``allow_low``), else raise ValueError."""
    rng = f">= {low:g}" if allow_low else f"> {low:g}"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a number {rng} {unit}, got {value!r}") from None
    if not math.isfinite(x) or x < low or (x == low and not allow_low):
        raise ValueError(f"`{name}` must be finite and {rng} {unit}, got {value!r}")
    return x


def parse_enum(enum_type: type[Enum], name: str, value: object) -> Enum:
    """Parse an Enum member from itself or its string value, naming the allowed values."""
    if isinstance(value, enum_type):
        return value
    for member in enum_type:
        if value == member.value:
            return member
    allowed = " | ".join(f'"{m.value}"' for m in enum_type)
    raise ValueError(f"`{name}` must be one of {allowed}, got {value!r}")


class Gravity(str, Enum):
    """Where the weight acts."""

    WHEEL = "wheel"  # the paper's Eq. 8: P0 = (m1+...+mN) g at the wheel, sprung masses weightless
    EACH = "each"  # physical: each mass carries its own weight m_i g

    __str__ = str.__str__  # the value, as in f-strings and messages
    __format__ = str.__format__


class InitialState(str, Enum):
    """How a run starts."""

    REST = "rest"  # the paper: all deflections and velocities zero, load applied suddenly
    STATIC = "static"  # static equilibrium on the (deflected) rail

    __str__ = str.__str__  # the value, as in f-strings and messages
    __format__ = str.__format__


@dataclass(frozen=True)
class ContactParams:
    """Contact law and its constants (the laws' formulas: :mod:`vehicle_model.contact_laws`).

    law  ContactLaw
    C_H  Hertz constant [N/m^1.5] (Table 1: 98.92 GN/m^1.5)
    k_c  linear contact stiffness [N/m]; default is the linearised Hertz stiffness
         1.5 C_H^(2/3) P0^(1/3) of Table 1 at P0 = 98.1 kN
    """

    law: ContactLaw = ContactLaw.HERTZ
    C_H: float = 98.92e9
    k_c: float = 1.5e9

    def __post_init__(self) -> None:
        object.__setattr__(self, "law", parse_enum(ContactLaw, "law", self.law))
        object.__setattr__(self, "C_H", check_number("C_H", self.C_H, "N/m^1.5"))
        object.__setattr__(self, "k_c", check_number("k_c", self.k_c, "N/m"))


@dataclass(frozen=True)
class ChainParams:
    """The paper's chain oscillator (Fig. 2): masses m[0] (wheel) .. m[N-1], springs k[i]
    and dashpots c[i] between masses i and i+1.  Defaults: Table 1 (N = 3, damped).

    m  masses [kg] (> 0), N >= 1
    k  spring stiffnesses [N/m] (> 0), N-1 of them
    c  dashpot coefficients [N.s/m] (>= 0), N-1 of them
    g  gravitational acceleration [m/s^2] (> 0)
    gravity  Gravity convention
    """

    m: tuple[float, ...] = (1125.0, 2000.0, 6875.0)
    k: tuple[float, ...] = (6.3e6, 390e3)
    c: tuple[float, ...] = (23e3, 20e3)
    g: float = 9.81
    gravity: Gravity = field(default=Gravity.WHEEL)

    def __post_init__(self) -> None:
        m = tuple(check_number(f"m[{i + 1}]", x, "kg") for i, x in enumerate(self.m))
        if len(m) < 1:
            raise ValueError("`m` must hold at least one mass (N >= 1), got none")
        n = len(m)
        if len(self.k) != n - 1 or len(self.c) != n - 1:
            raise ValueError(
                f"`k` and `c` must hold N-1 = {n - 1} values for N = {n} masses, "
                f"got {len(self.k)} and {len(self.c)}"
            )
        k = tuple(check_number(f"k[{i + 1}]", x, "N/m") for i, x in enumerate(self.k))
        c = tuple(check_number(f"c[{i + 1}]", x, "N.s/m", allow_low=True) for i, x in enumerate(self.c))
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "g", check_number("g", self.g, "m/s^2"))
        object.__setattr__(self, "gravity", parse_enum(Gravity, "gravity", self.gravity))

    @property
    def N(self) -> int:
        return len(self.m)

    @property
    def P0(self) -> float:
        """Static load (m1 + ... + mN) g [N] (Eq. 8)."""
        return sum(self.m) * self.g
