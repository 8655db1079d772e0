"""The track as a fixed-step co-simulation component: input P, outputs w0, z, u_rail.

The rail response at the contact is pluggable (:class:`RailResponse`): the paper's
quasi-static receptance (Eq. 5, w0 = alpha(0; v) P) or a dynamic realisation of the
moving Green's function.  The irregularity is sampled under the wheel at x = v t.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from cosim_component import InputMode, SampledComponent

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


@dataclass(frozen=True, eq=False)
class TrackState:
    """Time t [s], contact force P [N] and response state r at that instant."""

    t: float
    P: float
    r: Any

    def copy(self) -> "TrackState":
        r = self.r.copy() if isinstance(self.r, np.ndarray) else self.r
        return TrackState(self.t, self.P, r)


#: How the rail response takes the contact force over a step (see TrackSetup).
HOLDS = ("linear", "end")


@dataclass(frozen=True, eq=False)
class TrackSetup:
    """Track, speed v [m/s], irregularity and rail response; the wheel is at x = v t.

    hold: how the contact force is taken over a step by the rail response --
    "linear" (first-order hold from the previous accepted value, second order) or "end"
    (held at the step-end value, first order).  "end" is what rigid permanent contact
    against the dynamic track needs: there P solves a first-kind Volterra equation
    (w0 = h * P prescribed), and its product-trapezoidal discretisation is unstable
    (the weight of P_n exceeds that of P_{n+1} because h(t) ~ sqrt(t)); see
    docs/dynamic-track.md.  The quasi-static response ignores it.
    """

    params: TrackParams
    v: float
    irregularity: Irregularity = NoIrregularity()
    response: RailResponse | None = None  # default: quasi-static
    hold: str = "linear"

    def __post_init__(self) -> None:
        object.__setattr__(self, "v", check_speed(self.params, self.v))
        if self.response is None:
            object.__setattr__(self, "response", QuasiStaticResponse(alpha0(self.params, self.v)))
        if self.hold not in HOLDS:
            allowed = " | ".join(f'"{h}"' for h in HOLDS)
            raise ValueError(f"`hold` must be one of {allowed}, got {self.hold!r}")


def make_track_component(
    setup: TrackSetup, input_mode: InputMode = InputMode.SAMPLE
) -> SampledComponent[TrackState]:
    """A :class:`SampledComponent` for the track (input P, outputs w0, z, u_rail)."""
    resp, v, irr = setup.response, setup.v, setup.irregularity
    linear = setup.hold == "linear"

    def initial(P: float) -> TrackState:
        return TrackState(0.0, P, resp.initial(P))

    def advance(s: TrackState, P_end: float, t_end: float, h: float) -> TrackState:
        return TrackState(t_end, P_end, resp.advance(s.r, s.P if linear else P_end, P_end, h))

    def outputs(s: TrackState) -> dict[str, float]:
        w0 = resp.deflection(s.r, s.P)
        z = irr(v * s.t)
        return {"w0": w0, "z": z, "u_rail": w0 + z}

    return SampledComponent(initial, advance, outputs, input_mode, copy_state=TrackState.copy)
