"""A rounded (haversine) wheel flat as a wheel-rail irregularity z(x) [m], positive downward.

A flat of length L [m] on a wheel of radius R [m] has the depth d = L^2 / (16 R) of the usual
rounded-flat approximation (e.g. Wu & Thompson (2002), "A hybrid model for the noise generation
due to railway wheel flats", J. Sound Vib.; a new, chordal flat has d = R (1 - cos theta),
sin theta = L/(2R), ~ L^2/(8R)).  While the flat passes the contact, the wheel centre must drop
into it by

    z(s) = (d/2) (1 - cos(2 pi s / L))   for 0 <= s <= L, else 0,

with s the distance rolled since the flat's leading edge reached the rail, taken modulo the
circumference 2 pi R: the flat is on the wheel, so it returns every revolution whatever the
rail does.  With Eq. 17, xi = w_wheel - (w0 + z), z >= 0 acts like a dip in the rail.

Loss of contact (:func:`impact_threshold_speed`): a wheel that follows the dip exactly on a
rigid rail needs the downward acceleration z'' = 2 pi^2 d v^2 / L^2 at the flat's edges; it
leaves the rail when that exceeds P0 / m_wheel.  This is the rigid-constraint criterion v_c.
A compliant, undamped contact loses contact earlier, because z'' jumps from 0 to its maximum A
at the leading edge and the contact spring overshoots the step, by the same amount whatever
its stiffness.  For a slow passage (A nearly constant over one swing of the wheel on the
contact spring) energy conservation gives loss of contact at A = P0/(2 m) for a linear spring
(v_c/sqrt(2)) and at A = (3/5) P0/m for the Hertz law P = C_H xi^1.5, i.e. at sqrt(3/5) v_c =
0.775 v_c.  For m = 1125 kg, R = 0.46 m, L = 60 mm and C_H = 98.92e9 N/m^1.5 the simulated
speed is 0.784 v_c (tests/test_wheel_flat.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .params import check_positive

#: Largest accepted depth as a fraction of the radius.  Real flats are a few mm deep on wheels
#: of ~0.45 m radius (d/R < 1 %); the haversine shape and d = L^2/(16R) assume L << R, and at
#: d = R/20 the default depth already needs L ~ 0.9 R.
MAX_DEPTH_RATIO = 0.05


@dataclass(frozen=True)
class WheelFlat:
    """A haversine flat z(x) [m] at wheel position x [m] along the rail.

    length  flat length L [m], 0 < L < 2 pi R
    radius  wheel radius R [m] (> 0)
    depth   flat depth d [m], 0 < d <= R/20; default L^2/(16 R)
    x0      wheel position [m] at which the flat's leading edge first meets the rail
    """

    length: float
    radius: float
    depth: float | None = None
    x0: float = 0.0

    def __post_init__(self) -> None:
        L = check_positive("length", self.length, "m")
        R = check_positive("radius", self.radius, "m")
        if not L < 2.0 * math.pi * R:
            raise ValueError(f"`length` must be < 2 pi radius = {2.0 * math.pi * R:g} m, got {self.length!r}")
        d = L * L / (16.0 * R) if self.depth is None else check_positive("depth", self.depth, "m")
        if not d <= MAX_DEPTH_RATIO * R:
            what = "`depth`" if self.depth is not None else "`depth` = length^2/(16 radius)"
            raise ValueError(f"{what} must be <= radius/20 = {MAX_DEPTH_RATIO * R:g} m, got {d!r}")
        x0 = float(self.x0)
        if not math.isfinite(x0):
            raise ValueError(f"`x0` must be a finite position in m, got {self.x0!r}")
        for name, value in (("length", L), ("radius", R), ("depth", d), ("x0", x0)):
            object.__setattr__(self, name, value)

    @property
    def circumference(self) -> float:
        """2 pi R [m]: the flat meets the rail again after each revolution."""
        return 2.0 * math.pi * self.radius

    def shape(self, s: float) -> float:
        """z [m] at the distance s [m] rolled since the leading edge met the rail, 0 <= s < 2 pi R."""
        if 0.0 <= s <= self.length:
            return 0.5 * self.depth * (1.0 - math.cos(2.0 * math.pi * s / self.length))
        return 0.0

    def __call__(self, x: float) -> float:
        """z(x) [m] at wheel position x [m]; 0 before x0."""
        if x < self.x0:
            return 0.0
        return self.shape(math.fmod(x - self.x0, self.circumference))

    def values(self, x: ArrayLike) -> np.ndarray:
        """z at each wheel position of ``x`` [m] (vectorised :meth:`__call__`)."""
        xs = np.asarray(x, dtype=float)
        s = np.fmod(xs - self.x0, self.circumference)
        on = (xs >= self.x0) & (s <= self.length)
        return np.where(on, 0.5 * self.depth * (1.0 - np.cos(2.0 * math.pi * s / self.length)), 0.0)


def impact_threshold_speed(flat: WheelFlat, P0: float, m_wheel: float) -> float:
    """Speed [m/s] above which a wheel of mass m_wheel [kg] pressed by P0 [N] leaves a rigid rail.

    From 2 pi^2 d v^2 / L^2 = P0 / m_wheel (rigid contact, no suspension, the wheel following the
    haversine dip): v = L sqrt(P0 / (2 pi^2 d m_wheel)); with d = L^2/(16R) and P0 = m g it is
    sqrt(8 g R)/pi, independent of L.  An undamped Hertz contact loses contact already at about
    sqrt(3/5) of this speed (see the module docstring).
    """
    p = check_positive("P0", P0, "N")
    m = check_positive("m_wheel", m_wheel, "kg")
    return flat.length * math.sqrt(p / (2.0 * math.pi**2 * flat.depth * m))
