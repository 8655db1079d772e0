"""A time-varying external load on one vehicle degree of freedom.

The vehicle equations (:mod:`vehicle_model.linear`) become

    M x'' + C x' + K x = G + e_j F(t) - e_w P

with F(t) [N], positive downward like G, on the degree of freedom j.  Newmark's rule
evaluates the load at the step end, like the contact force, so it enters the step
affinely and is handled by linearity (:class:`vehicle_model.newmark.NewmarkStepper`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True, eq=False)
class ExtraLoad:
    """F(t) [N], positive downward, on degree of freedom ``dof`` (0-based).

    dof    index of the loaded degree of freedom (0-based)
    force  t [s] -> F [N]; called with the end time of every step and with ``t0``
    t0     start time [s]: the initial state is in equilibrium of accelerations with
           F(t0) (and, for a static start, in static equilibrium under G + e_j F(t0))
    """

    dof: int
    force: Callable[[float], float]
    t0: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.dof, bool) or not isinstance(self.dof, int) or self.dof < 0:
            raise ValueError(f"`dof` must be an index >= 0, got {self.dof!r}")
        if not callable(self.force):
            raise ValueError(f"`force` must be a function of t [s] giving N, got {self.force!r}")
        if not math.isfinite(self.t0):
            raise ValueError(f"`t0` must be a finite time in s, got {self.t0!r}")

    def at(self, t: float) -> float:
        """F(t) [N]; a ValueError if it is not finite."""
        value = float(self.force(t))
        if not math.isfinite(value):
            raise ValueError(f"external load F({t:g} s) must be finite N, got {value!r}")
        return value
