"""The track under the moving wheel as a pure discrete-time model: input P, outputs w0, z, u_rail.

``initial(setup, P)``, ``advance(setup, state, P_end, t_end, h)`` and ``outputs(setup, state)``
are pure functions of immutable values; the co-simulation core wraps them with FMI input
semantics.  The rail response at the contact is pluggable (:class:`RailResponse`): the
paper's quasi-static receptance (Eq. 5, w0 = alpha(0; v) P) or a dynamic realisation of the
moving Green's function (:mod:`track_model.realisation`).  The irregularity is sampled under
the wheel at x = v t (Eq. 17–18).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Protocol

import numpy as np

from .irregularity import Irregularity, NoIrregularity
from .params import TrackParams, check_speed
from .receptance import alpha0


class RailResponse(Protocol):
    """Rail deflection under the moving load, as a discrete-time system in P [N]."""

    def initial(self, P: float) -> Any:
        """Internal state at the start for a contact force P (any object, copyable)."""

    def deflection(self, r: Any, P: float) -> float:
        """w0 [m] for internal state r and the current force P."""

    def advance(self, r: Any, P_start: float, P_end: float, h: float) -> Any:
        """Internal state one step of h [s] later, P linear from P_start to P_end."""


@dataclass(frozen=True)
class QuasiStaticResponse:
    """Eq. 5: w0 = alpha(0; v) P; the track is a spring of stiffness 1/alpha(0) (no memory)."""

    alpha0: float

    def initial(self, P: float) -> None:
        return None

    def deflection(self, r: None, P: float) -> float:
        return self.alpha0 * P

    def advance(self, r: None, P_start: float, P_end: float, h: float) -> None:
        return None


class Hold(str, Enum):
    """How the rail response takes the contact force over a step (see :class:`TrackSetup`)."""

    LINEAR = "linear"  # first-order hold from the previous accepted value: second order
    END = "end"  # held at the step-end value: first order

    __str__ = str.__str__
    __format__ = str.__format__


@dataclass(frozen=True, eq=False)
class TrackState:
    """Time t [s], contact force P [N] and response state r at that instant."""

    t: float
    P: float
    r: Any

    def copy(self) -> "TrackState":
        r = self.r.copy() if isinstance(self.r, np.ndarray) else self.r
        return TrackState(self.t, self.P, r)


@dataclass(frozen=True, eq=False)
class TrackSetup:
    """Track, speed v [m/s], irregularity and rail response; the wheel is at x = v t.

    hold: how the contact force is taken over a step by the rail response --
    ``Hold.LINEAR`` (first-order hold from the previous accepted value, second order) or
    ``Hold.END`` (held at the step-end value, first order).  END is what rigid permanent
    contact against the dynamic track needs: there P solves a first-kind Volterra equation
    (w0 = h * P prescribed), and its product-trapezoidal discretisation is unstable (the
    weight of P_n exceeds that of P_{n+1} because h(t) ~ sqrt(t)); see
    docs/dynamic-track.md.  The quasi-static response ignores it.
    """

    params: TrackParams
    v: float
    irregularity: Irregularity = NoIrregularity()
    response: RailResponse | None = None  # default: quasi-static
    hold: Hold = Hold.LINEAR

    def __post_init__(self) -> None:
        object.__setattr__(self, "v", check_speed(self.params, self.v))
        if self.response is None:
            object.__setattr__(self, "response", QuasiStaticResponse(alpha0(self.params, self.v)))
        try:
            object.__setattr__(self, "hold", Hold(self.hold))
        except ValueError:
            allowed = " | ".join(f'"{h.value}"' for h in Hold)
            raise ValueError(f"`hold` must be one of {allowed}, got {self.hold!r}") from None


#: Names of the track's outputs, in the order :func:`outputs` gives them.
OUTPUT_NAMES = ("w0", "z", "u_rail")


def initial(setup: TrackSetup, P: float) -> TrackState:
    """The state at t = 0 under the contact force P [N] (the response's own start)."""
    return TrackState(0.0, P, setup.response.initial(P))


def advance(setup: TrackSetup, state: TrackState, P_end: float, t_end: float, h: float) -> TrackState:
    """The state at t_end = state.t + h [s] with the contact force P_end [N] at the step end."""
    P_start = state.P if setup.hold is Hold.LINEAR else P_end
    return TrackState(t_end, P_end, setup.response.advance(state.r, P_start, P_end, h))


def outputs(setup: TrackSetup, state: TrackState) -> dict[str, float]:
    """w0 (rail deflection at the contact), z (irregularity at x = v t) and u_rail = w0 + z [m]."""
    w0 = setup.response.deflection(state.r, state.P)
    z = setup.irregularity(setup.v * state.t)
    return {"w0": w0, "z": z, "u_rail": w0 + z}
