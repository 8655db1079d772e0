"""The track under the moving wheel(s) as a pure discrete-time model: input P, outputs w0, z, u_rail.

``initial(setup, P)``, ``advance(setup, state, P_end, t_end, h)`` and ``outputs(setup, state)``
are pure functions of immutable values; the co-simulation core wraps them with FMI input
semantics.  The rail response at the contact is pluggable (:class:`RailResponse`): the
paper's quasi-static receptance (Eq. 5, w0 = alpha(0; v) P) or a dynamic realisation of the
moving Green's function (:mod:`track_model.realisation`).  The irregularity is sampled under
the wheel at x = v t (Eq. 17–18).

Several contacts (``trailing`` a_i [m], contact i at x = v t - a_i): the input and outputs
are vectors (P[i], w0[i], z[i], u_rail[i]), the response couples them through the rail
(:mod:`track_model.multi_contact`: u_i = sum_j alpha(0; v, a_j - a_i) P_j quasi-statically,
or the per-offset moving Green's functions), and each wheel sees the irregularity at its
own position.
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
    """Time t [s], contact force P [N] and response state r at that instant; w0 [m] the rail
    deflections under the contacts there when the response gave them with the state (several
    contacts, :meth:`track_model.multi_contact.DynamicMultiResponse.step`), else None."""

    t: float
    P: float
    r: Any
    w0: list[float] | None = None

    def copy(self) -> "TrackState":
        r = self.r.copy() if isinstance(self.r, np.ndarray) else self.r
        return TrackState(self.t, self.P, r, self.w0)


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
    trailing: tuple[float, ...] = (0.0,)  # a_i [m]: how far contact i trails contact 1
    # per contact: an irregularity that moves with the wheel (a wheel flat, track_model.wheel_flat),
    # z_i(x_i) at the wheel's position x_i = v t - a_i, added to the rail's; None: none
    wheel_irregularities: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "v", check_speed(self.params, self.v))
        trailing = tuple(float(a) for a in self.trailing)
        object.__setattr__(self, "trailing", trailing)
        wheels = tuple(self.wheel_irregularities)
        if len(wheels) > len(trailing) or not all(w is None or callable(w) for w in wheels):
            raise ValueError(f"`wheel_irregularities` must hold at most {len(trailing)} irregularities "
                             f"(one per contact) or None, got {self.wheel_irregularities!r}")
        object.__setattr__(self, "wheel_irregularities", wheels)
        if self.response is None:
            if len(trailing) > 1:
                from .multi_contact import quasi_static_multi_response

                object.__setattr__(self, "response", quasi_static_multi_response(self.params, self.v, trailing))
            else:
                object.__setattr__(self, "response", QuasiStaticResponse(alpha0(self.params, self.v)))
        try:
            object.__setattr__(self, "hold", Hold(self.hold))
        except ValueError:
            allowed = " | ".join(f'"{h.value}"' for h in Hold)
            raise ValueError(f"`hold` must be one of {allowed}, got {self.hold!r}") from None


    @property
    def n_contacts(self) -> int:
        return len(self.trailing)


def initial(setup: TrackSetup, P) -> TrackState:  # noqa: ANN001
    """The state at t = 0 under the contact force P [N] (the response's own start; one
    value per contact for several)."""
    return TrackState(0.0, P, setup.response.initial(P))


def advance(setup: TrackSetup, state: TrackState, P_end, t_end: float, h: float) -> TrackState:  # noqa: ANN001
    """The state at t_end = state.t + h [s] with the contact force P_end [N] at the step end."""
    P_start = state.P if setup.hold is Hold.LINEAR else P_end
    step = getattr(setup.response, "step", None)
    if step is not None:  # the state and the deflections together (several contacts, dynamic)
        r, w0 = step(state.r, P_start, P_end, h)
        return TrackState(t_end, P_end, r, w0)
    return TrackState(t_end, P_end, setup.response.advance(state.r, P_start, P_end, h))


def outputs(setup: TrackSetup, state: TrackState) -> tuple[float, ...]:
    """w0 (rail deflection at the contact), z (irregularity at x = v t, the rail's plus the
    wheel's own, e.g. a flat) and u_rail = w0 + z [m], in this order; for several contacts
    all w0_i, then all z_i, then all u_rail_i, wheel i at x = v t - a_i (their names:
    :func:`wheelrail.cosim.interface.track_output_names`)."""
    if len(setup.trailing) == 1:
        w0 = setup.response.deflection(state.r, state.P)
        x = setup.v * state.t
        z = setup.irregularity(x)
        if setup.wheel_irregularities and setup.wheel_irregularities[0] is not None:
            z += setup.wheel_irregularities[0](x)
        return (w0, z, w0 + z)
    w0 = state.w0 if state.w0 is not None else setup.response.deflections(state.r, state.P).tolist()
    x = setup.v * state.t
    z = [setup.irregularity(x - a) for a in setup.trailing]
    for i, flat in enumerate(setup.wheel_irregularities):
        if flat is not None:
            z[i] += flat(x - setup.trailing[i])
    return (*w0, *z, *[w + zi for w, zi in zip(w0, z)])
