"""Parameters of the discretely supported track (issue 22), validated at construction.

Defaults are ``ballasted-uic60``: a UIC60 rail (E, I, A, rho, G, kappa) on pads, half-sleepers
and ballast every 0.6 m, per rail (values of the issue; the usual ranges are in Knothe &
Grassie 1993 and Sheng, Jones & Thompson 2005).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class RailKind(str, Enum):
    """The rail's beam theory."""

    TIMOSHENKO = "timoshenko"  # shear deformation and rotary inertia
    EULER_BERNOULLI = "euler-bernoulli"  # same E, I and rho*A; no shear, no rotary inertia

    __str__ = str.__str__
    __format__ = str.__format__


# (field, unit, lower bound, lower bound allowed, upper bound or None)
_RANGES: tuple[tuple[str, str, float, bool, float | None], ...] = (
    ("d", "m", 0.0, False, None),
    ("E", "Pa", 0.0, False, None),
    ("G", "Pa", 0.0, False, None),
    ("kappa", "1", 0.0, False, 1.0),  # a shear coefficient above 1 has no physical meaning
    ("A", "m^2", 0.0, False, None),
    ("rho", "kg/m^3", 0.0, False, None),
    ("I", "m^4", 0.0, False, None),
    ("beta_r", "s", 0.0, True, None),
    ("k_p", "N/m", 0.0, False, None),
    ("c_p", "N.s/m", 0.0, True, None),
    ("m_s", "kg", 0.0, False, None),
    ("k_b", "N/m", 0.0, False, None),
    ("c_b", "N.s/m", 0.0, True, None),
)


def _check(name: str, value: object, unit: str, lo: float, lo_ok: bool, hi: float | None) -> float:
    """``float(value)`` or a one-line ``ValueError`` naming the field, its unit and its range."""
    rng = (">= " if lo_ok else "> ") + f"{lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a number {rng} {unit}, got {value!r}") from None
    bad_lo = x < lo or (x == lo and not lo_ok)
    if not math.isfinite(x) or bad_lo or (hi is not None and x > hi):
        raise ValueError(f"`{name}` must be finite and {rng} {unit}, got {value!r}")
    return x


@dataclass(frozen=True)
class DiscreteTrackParams:
    """One rail on discrete supports.

    d       sleeper spacing [m]
    E, G    Young's and shear moduli of the rail [Pa]
    kappa   shear coefficient [1] (Timoshenko only)
    A, I    cross-section area [m^2] and second moment of area [m^4]
    rho     density [kg/m^3]
    beta_r  Kelvin–Voigt rail damping [s]: E(1 + beta_r d/dt), G(1 + beta_r d/dt)
    rail    beam theory (:class:`RailKind`)
    k_p, c_p  pad stiffness [N/m] and damping [N.s/m], rail to sleeper
    m_s     half-sleeper mass [kg]
    k_b, c_b  ballast stiffness [N/m] and damping [N.s/m], sleeper to ground
    """

    d: float = 0.6
    E: float = 2.1e11
    G: float = 8.1e10
    kappa: float = 0.4
    A: float = 7.69e-3
    rho: float = 7850.0
    I: float = 3.055e-5
    beta_r: float = 1.6e-6
    rail: RailKind = RailKind.TIMOSHENKO
    k_p: float = 2.0e8
    c_p: float = 2.8e4
    m_s: float = 140.0
    k_b: float = 4.0e7
    c_b: float = 4.7e4

    def __post_init__(self) -> None:
        for name, unit, lo, lo_ok, hi in _RANGES:
            object.__setattr__(self, name, _check(name, getattr(self, name), unit, lo, lo_ok, hi))
        try:
            object.__setattr__(self, "rail", RailKind(self.rail))
        except ValueError:
            allowed = " | ".join(f'"{k.value}"' for k in RailKind)
            raise ValueError(f"`rail` must be one of {allowed}, got {self.rail!r}") from None

    @property
    def EI(self) -> float:
        """Bending stiffness [N.m^2]."""
        return self.E * self.I

    @property
    def rhoA(self) -> float:
        """Mass per unit length [kg/m]."""
        return self.rho * self.A

    @property
    def timoshenko(self) -> bool:
        return self.rail is RailKind.TIMOSHENKO

    @property
    def shear_flexibility(self) -> float:
        """1/(kappa G A) [1/N]; 0 for an Euler–Bernoulli rail (no shear deformation)."""
        return 1.0 / (self.kappa * self.G * self.A) if self.timoshenko else 0.0

    @property
    def rotary_inertia(self) -> float:
        """rho I [kg.m] per unit length; 0 for an Euler–Bernoulli rail."""
        return self.rho * self.I if self.timoshenko else 0.0

    @property
    def support_stiffness(self) -> float:
        """Static stiffness of one support, pad in series with ballast [N/m]."""
        return self.k_p * self.k_b / (self.k_p + self.k_b)

    def support_impedance(self, omega):  # noqa: ANN001, ANN201
        """Dynamic stiffness of one support seen by the rail [N/m], complex, at omega [rad/s]:
        the pad in series with the sleeper mass on the ballast."""
        pad = self.k_p + 1j * omega * self.c_p
        below = self.k_b + 1j * omega * self.c_b - omega**2 * self.m_s
        return pad * below / (pad + below)
