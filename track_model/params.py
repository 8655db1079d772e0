"""Track parameters (paper Eq. 1, Table 1) with validation at construction."""
from __future__ import annotations

import math
from dataclasses import dataclass


def check_positive(name: str, value: float, unit: str, allow_zero: bool = False) -> float:
    """Return ``float(value)`` or raise ``ValueError`` naming the parameter and its range."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(x):
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be finite and {rng} {unit}, got {value!r}")
    if x < 0 or (x == 0 and not allow_zero):
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be {rng} {unit}, got {value!r}")
    return x


@dataclass(frozen=True)
class TrackParams:
    """Euler–Bernoulli rail on a Pasternak shear layer and a viscoelastic Winkler layer (Eq. 1).

    Defaults are the paper's Table 1.

    E    Young's modulus of the rail [Pa]
    I    second moment of area of the rail [m^4]
    rho  mass per unit length [kg/m]
    K0   Winkler stiffness per unit length [N/m^2]
    c    viscous damping per unit length [N.s/m^2]
    G_P  shear modulus of the Pasternak layer [N/m^2 per unit length, i.e. Pa]
    H_P  height of the Pasternak layer [m];  K1 = G_P * H_P [N]
    """

    E: float = 210e9
    I: float = 3055e-8
    rho: float = 60.0
    K0: float = 4.08e6
    c: float = 1.56e3
    G_P: float = 43.3e6
    H_P: float = 0.3

    def __post_init__(self) -> None:
        for name, unit, zero_ok in (
            ("E", "Pa", False),
            ("I", "m^4", False),
            ("rho", "kg/m", False),
            ("K0", "N/m^2", False),
            ("c", "N.s/m^2", True),
            ("G_P", "Pa", True),
            ("H_P", "m", True),
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name), unit, zero_ok))

    @property
    def EI(self) -> float:
        """Bending stiffness [N.m^2]."""
        return self.E * self.I

    @property
    def K1(self) -> float:
        """Pasternak shear parameter K1 = G_P*H_P [N] (Eq. 1)."""
        return self.G_P * self.H_P

    @property
    def v_cr(self) -> float:
        """Critical velocity sqrt((K1 + 2 sqrt(EI K0))/rho) [m/s] of the undamped beam."""
        return math.sqrt((self.K1 + 2.0 * math.sqrt(self.EI * self.K0)) / self.rho)

    @property
    def cutoff_frequency(self) -> float:
        """Cut-off angular frequency sqrt(K0/rho) [rad/s] of the beam on its foundation."""
        return math.sqrt(self.K0 / self.rho)


class Speed(float):
    """A load speed [m/s] that :func:`check_speed` accepted for a track of critical velocity
    ``v_cr``.  Validated once at the boundary, it is trusted below it: ``check_speed`` returns
    it unchanged for any track with that v_cr, so the functions that call each other here do
    not check it again.  It is the float it holds (arithmetic gives plain floats)."""

    __slots__ = ("v_cr",)
    v_cr: float

    def __new__(cls, value: float, v_cr: float) -> "Speed":
        speed = super().__new__(cls, value)
        speed.v_cr = v_cr
        return speed

    def __reduce__(self):  # noqa: ANN204 (pickles, e.g. to Dask workers, with its v_cr)
        return (Speed, (float(self), self.v_cr))


def check_speed(params: TrackParams, v: float) -> Speed:
    """Validate the load speed ``v`` [m/s]: 0 <= v < v_cr (no steady receptance at or above v_cr);
    a :class:`Speed` already checked against this v_cr is returned as it is."""
    if isinstance(v, Speed) and v.v_cr == params.v_cr:
        return v
    x = check_positive("v", v, "m/s", allow_zero=True)
    if x >= params.v_cr:
        raise ValueError(
            f"`v` must be >= 0 and < v_cr = {params.v_cr:.6g} m/s (critical velocity), got {v!r}"
        )
    return Speed(x, params.v_cr)
