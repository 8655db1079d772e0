"""Co-simulation input semantics of a discrete-time model, shared by every FMU and the
in-process backend (plain Python: no FMI, no numpy).

A model supplies a pure step ``advance(state, input_end, t_end, h) -> state`` from
t_end - h to t_end, whose integrator is implicit in the input at the step end (and
interpolates it linearly from ``state``'s own input value), and ``outputs(state) -> dict``.
Steps may vary in length; time is passed in, never accumulated.

:class:`SampledComponent` turns it into something a co-simulation master can drive, with
one of two input semantics (:class:`InputMode`):

``SAMPLE`` (standard FMI, the default)
    The input set at communication point t is the value *at t*.  The step [t-h, t] that
    ends at t is kept pending until the next ``do_step``: reading outputs at t after
    setting the input at t re-runs the pending step with that end value, so outputs
    depend directly on inputs (feedthrough), and a master can solve the algebraic loop
    at t.  ``do_step(t, h)`` accepts the pending step and starts the next one with the
    input held until a new value is set.

``STEP_END``
    The input set before ``do_step(t, h)`` is the value at t + h (linearly interpolated
    from the previous accepted value over the step).  This is what a master that
    iterates whole steps with rollback needs.

Both give the same discrete trajectory when the master makes inputs and outputs agree.
"""
from __future__ import annotations

import copy
from typing import Any, Callable, Generic, Mapping, TypeVar, Union

from ..choices import Choice

S = TypeVar("S")
#: An input value: a float, or one float per contact (a tuple, immutable like the states).
Value = Union[float, tuple]


def as_input(value: Any) -> Value:
    """``value`` as an input: a float, or a tuple of floats for several values."""
    if isinstance(value, float):
        return value
    if isinstance(value, (tuple, list)) or getattr(value, "ndim", 0) > 0:
        return tuple(map(float, value))
    return float(value)


class InputMode(Choice):
    SAMPLE = "sample"
    STEP_END = "step-end"


class SampledComponent(Generic[S]):
    """Fixed-step component with a pure ``advance`` and FMI-style input semantics.

    initial(u0) -> state at the start point for input value u0
    advance(state, u_end, t_end, h) -> state at t_end, input u_end at the step end
    outputs(state) -> output values
    """

    def __init__(
        self,
        initial: Callable[[float], S],
        advance: Callable[[S, float, float, float], S],
        outputs: Callable[[S], dict[str, float]],
        input_mode: InputMode = InputMode.SAMPLE,
        start_input: Value = 0.0,
        copy_state: Callable[[S], S] = copy.deepcopy,
    ) -> None:
        self._initial, self._advance, self._outputs = initial, advance, outputs
        self._copy = copy_state
        self.input_mode = input_mode
        self._input = as_input(start_input)  # latest input value set
        self._accepted: S | None = None  # state at the last accepted point (None: not started)
        self._pending: S | None = None  # SAMPLE: state at the current point, given the input
        self._step: tuple[float, float] | None = None  # SAMPLE: (t_end, h) of the pending step
        self._out_state: S | None = None
        self._out_values: dict[str, float] = {}

    @property
    def started(self) -> bool:
        """Whether the start state is fixed (STEP_END: by :meth:`start`; SAMPLE: by the
        first step)."""
        return self._accepted is not None

    def start(self) -> None:
        """Fix the start state from the input value set so far (the value at the start
        time).  Required before the first step in STEP_END mode; in SAMPLE mode the start
        state keeps following the input until the first step, so this is a no-op."""
        if self.input_mode is InputMode.STEP_END and self._accepted is None:
            self._accepted = self.current()
            self._pending = None

    # -- inputs and outputs --------------------------------------------------------
    def set_input(self, value: Value) -> None:
        self._input = as_input(value)
        if self.input_mode is InputMode.SAMPLE or self._accepted is None:
            self._pending = None  # recompute lazily with the new value

    def current(self) -> S:
        """The state at the current communication point, given the latest input."""
        if self.input_mode is InputMode.STEP_END and self._accepted is not None:
            return self._accepted
        if self._pending is None:
            if self._accepted is None:
                self._pending = self._initial(self._input)
            else:
                t_end, h = self._step
                self._pending = self._advance(self._accepted, self._input, t_end, h)
        return self._pending

    def outputs(self) -> dict[str, float]:
        cur = self.current()
        if cur is not self._out_state:  # states are immutable: outputs cached per state
            self._out_state, self._out_values = cur, self._outputs(cur)
        return self._out_values

    # -- stepping ------------------------------------------------------------------
    def do_step(self, t: float, h: float) -> None:
        """Advance from t to t + h (see the module docstring for what the input means)."""
        if self.input_mode is InputMode.STEP_END:
            if self._accepted is None:
                raise RuntimeError("STEP_END component: call start() before the first step")
            self._accepted = self._advance(self._accepted, self._input, t + h, h)
            return
        self._accepted = self.current()
        self._pending = None  # next outputs: the new step with the input held
        self._step = (t + h, h)

    # -- state ---------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        return {
            "accepted": None if self._accepted is None else self._copy(self._accepted),
            "pending": None if self._pending is None else self._copy(self._pending),
            "input": self._input,
            "step": self._step,
        }

    def checkpoint(self) -> tuple:
        """What :meth:`restore` needs to undo the calls that follow (a refused ``do_step``):
        references, not copies -- model states are immutable values, and nothing here
        changes one in place."""
        return self._accepted, self._pending, self._input, self._step

    def restore(self, checkpoint: tuple) -> None:
        """Go back to a :meth:`checkpoint` of this component."""
        self._accepted, self._pending, self._input, self._step = checkpoint

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Restore a snapshot of :meth:`get_state`.  The snapshot's model states are
        taken as they are (not copied again): model states are immutable values, and
        the snapshot was deep-copied when it was taken, so restoring it any number of
        times gives the same result."""
        self._accepted, self._pending = state["accepted"], state["pending"]
        self._input = as_input(state["input"])
        self._step = state["step"]
