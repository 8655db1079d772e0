"""The rate of a vehicle FMU's rail inputs over a step, for FMUs that can interpolate their inputs.

A vehicle FMU that holds its input u_rail over each step (standard FMI 2.0 semantics) makes the
coupling first order in the step: over [t, t + h] it sees u(t), off by u'(t) (t' - t).  One that
declares ``canInterpolateInputs="true"`` takes the input's first derivative as well
(``fmi2SetRealInputDerivatives``, order 1) and uses u(t) + (t' - t) du/dt over the step.

Where the master knows the rate, mode by mode (:mod:`wheelrail.cosim.coupling.schemes`):

* loop-solve (and the explicit coupling, a loop solve without feedthrough): both subsystems step
  from t, then the loop is solved at t + h; when the vehicle steps, u(t + h) is not known yet.
  What is known are the converged values of the previous communication points, so the rate is
  the backward difference (u(t) - u(t - h)) / h: the master's extrapolation FMI 2.0 describes.
  The linear input is then off by (t' - t) h u''/2 = O(h^2) over the step, one order better than
  the held one: the coupling becomes second order (tests/test_held_inputs.py).  The first step
  has no earlier point: its input is held (rate 0), an O(h^2) error once.
* iterate: a vehicle FMU is coupled by step iteration only when it takes its input as the step-end
  value (input_semantics = "step-end"), interpolating to it itself; it gets no derivative.

:class:`InputRate` is that backward difference, kept per instance; its memory is part of the
vehicle's state (saved and restored with the FMU's).
"""
from __future__ import annotations

import math
from typing import Sequence

#: What the run's summary says about how the vehicle FMU takes its rail input over a step.
HELD, INTERPOLATED, STEP_END = "held", "interpolated", "step-end"

#: The observed order in the communication step of the coupling with each (Richardson's p):
#: held inputs give 1; interpolated 2; a step-end FMU's own interpolation is unknown to the
#: master, so 1, the cautious choice (it overestimates a second-order error by at most 3x).
COUPLING_ORDER = {HELD: 1, INTERPOLATED: 2, STEP_END: 1}


def input_treatment(can_interpolate: bool, sample: bool) -> str:
    """How the FMU takes its input over a step: :data:`HELD`, :data:`INTERPOLATED` (standard
    semantics and canInterpolateInputs) or :data:`STEP_END` (input_semantics = "step-end")."""
    if not sample:
        return STEP_END
    return INTERPOLATED if can_interpolate else HELD


class InputRate:
    """du/dt over the step starting at t: the backward difference of the inputs at the last two
    communication points at which a step started (zeros at the first)."""

    def __init__(self, n_inputs: int) -> None:
        self._zeros = (0.0,) * n_inputs
        self._last: tuple[float, tuple[float, ...]] | None = None  # (t, inputs) of the last step's start

    def rate(self, t: float, values: Sequence[float]) -> tuple[float, ...]:
        """The rate for the step from ``t`` whose inputs at ``t`` are ``values``; remembers them."""
        now = tuple(values)
        last, self._last = self._last, (t, now)
        if last is None or not t > last[0] or math.isclose(t, last[0]):
            return self._zeros
        dt = t - last[0]
        return tuple((u - u0) / dt for u, u0 in zip(now, last[1]))

    def memory(self) -> tuple[float, tuple[float, ...]] | None:
        return self._last

    def restore(self, memory: tuple[float, tuple[float, ...]] | None) -> None:
        self._last = memory
