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
* iterate (step iteration with rollback): the master sets the latest iterate of u(t + h) before
  each try of the step, so the rate is (u(t + h) - u(t)) / h, with u(t) the value the step
  started from (the end value of the step before); the FMU gets u(t) as its input and that rate,
  i.e. the linear interpolation to the step-end value the iteration needs (the converged
  iteration is then implicit in the input, stable on the stiff loop, docs/interop.md), and
  u(t + h) again after the step for its outputs at t + h.  A held-input FMU cannot be iterated
  (refused); one that takes the step-end value itself (input_semantics = "step-end") gets no rate.

:class:`InputRate` (loop-solve) and :class:`StepEndRate` (iterate) keep what they need per
instance; their memory is part of the vehicle's state (saved and restored with the FMU's).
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
    """Loop-solve: du/dt over the step starting at t, the backward difference of the inputs at
    the last two communication points at which a step started (zeros at the first)."""

    def __init__(self, n_inputs: int) -> None:
        self._zeros = (0.0,) * n_inputs
        self._last: tuple[float, tuple[float, ...]] | None = None  # (t, inputs) of the last step's start

    def start(self, values: Sequence[float]) -> None:
        """Initialisation ended with inputs ``values`` (nothing to remember: the first step holds)."""

    def step(self, t: float, h: float, values: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(the inputs at ``t``, their rate) for the step from ``t`` whose inputs set are ``values``."""
        now = tuple(values)
        last, self._last = self._last, (t, now)
        if last is None or not t > last[0] or math.isclose(t, last[0]):
            return now, self._zeros
        dt = t - last[0]
        return now, tuple((u - u0) / dt for u, u0 in zip(now, last[1]))

    def memory(self) -> tuple[float, tuple[float, ...]] | None:
        return self._last

    def restore(self, memory: tuple[float, tuple[float, ...]] | None) -> None:
        self._last = memory


class StepEndRate:
    """Iterate: the inputs set before a step are its end values u(t + h); the step gets the
    inputs u(t) it starts from and the rate (u(t + h) - u(t)) / h."""

    def __init__(self, n_inputs: int) -> None:
        self._start: tuple[float, ...] = (0.0,) * n_inputs  # u(t): the end values of the step before

    def start(self, values: Sequence[float]) -> None:
        """Initialisation ended with inputs ``values``: u(t0)."""
        self._start = tuple(values)

    def step(self, t: float, h: float, values: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(u(t), the rate) for the step from ``t`` to the end values ``values``; the next step
        starts from them (a rollback restores :meth:`memory`)."""
        begin, self._start = self._start, tuple(values)
        return begin, tuple((u - u0) / h for u, u0 in zip(values, begin))

    def memory(self) -> tuple[float, ...]:
        return self._start

    def restore(self, memory: tuple[float, ...]) -> None:
        self._start = memory


def input_rate(n_inputs: int, iterate: bool) -> InputRate | StepEndRate:
    """What gives an interpolating FMU its rate in the coupling mode (module docstring)."""
    return StepEndRate(n_inputs) if iterate else InputRate(n_inputs)
