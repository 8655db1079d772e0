"""FMI 3.0's replacement for input derivatives: the importer's fmi3IntermediateUpdateCallback
setting the inputs on a line over the step (:mod:`wheelrail.host.input_derivatives`).

An FMU that declares ``providesIntermediateUpdate="true"`` and its inputs
``intermediateUpdate="true"`` may call, inside ``fmi3DoStep(t, h)``, the callback given at
instantiation with an ``intermediateUpdateTime`` t' in [t, t + h]; when it says
``intermediateVariableSetRequested``, the importer may set the inputs it registered in
``requiredIntermediateVariables`` to their values at t' by ``fmi3Set{VariableType}``, and if it does
not, the values set last remain (FMI 3.0, "Intermediate Update Mode").  :class:`IntermediateInputs`
answers a set request with u(t) + (t' - t) r: u(t) the inputs set before the step, r the rate
given for that step by :meth:`arm` (the rates the master computes for FMI 2.0's
``fmi2SetRealInputDerivatives``: :class:`~wheelrail.host.input_derivatives.InputRate`,
:class:`~wheelrail.host.input_derivatives.StepEndRate`).  A step without a rate, or a call
without a set request, sets nothing: the input is then held, as in standard semantics.

The rate is for the next step only (:meth:`end` forgets it), so it needs no place in a saved
state: the vehicle's rate memory is saved with the FMU's
(:class:`~wheelrail.host.foreign_vehicle.ForeignVehicle`).  The FMU's inputs after the step are
the values set last, at the last set request.

The callback runs inside the FMU's doStep, called back through ctypes: an exception raised there
would be printed and lost, the FMU carrying on.  So nothing escapes it: the first exception of a
step (an fmi3SetFloat64 the FMU refused, or any other) is kept, later calls of that step do
nothing, and :meth:`end` hands it to the subsystem, which raises it after doStep returns.
"""
from __future__ import annotations

from typing import Any, Callable

from fmpy.fmi3 import fmi3Float64


class IntermediateInputs:
    """The answers to an FMU's intermediate updates: :attr:`callback` is given at instantiation,
    the input buffer and how to set it once known (:meth:`bind`)."""

    def __init__(self) -> None:
        self.rate: Any = None  # the rate over the next step, in the input buffer's layout
        self._values: Any = None  # what a set request gets
        self._n = 0
        self._u0: Any = None  # u(t): the subsystem's input buffer
        self._set_values: Callable[[Any], None] | None = None
        self._armed = False
        self._start = 0.0
        self._failure: tuple[float, BaseException] | None = None
        self.calls = self.sets = 0  # over the instance's life: callbacks, and sets made in them

    def bind(self, inputs: Any, n_values: int, set_values: Callable[[Any], None]) -> None:
        """``inputs``: the buffer of the ``n_values`` inputs set before each step (u(t), read at
        each request); ``set_values(values)`` sets a buffer of that layout on the FMU (fmi3SetFloat64)."""
        self._u0, self._n, self._set_values = inputs, n_values, set_values
        self.rate, self._values = (fmi3Float64 * n_values)(), (fmi3Float64 * n_values)()

    def arm(self) -> None:
        """The next step's set requests get the line with :attr:`rate` (filled by the caller)."""
        self._armed = True

    def begin(self, t: float) -> None:
        """A doStep from ``t`` starts."""
        self._start, self._failure = t, None

    def end(self) -> tuple[float, BaseException] | None:
        """The doStep returned: forget the rate; (t', the exception) of the first request that
        failed, or None."""
        self._armed = False
        failure, self._failure = self._failure, None
        return failure

    def callback(self, environment: Any, time: float, set_requested: bool, get_allowed: bool,
                 step_finished: bool, can_return_early: bool, early_return_requested: Any,
                 early_return_time: Any) -> None:
        """fmi3IntermediateUpdateCallback (fmpy wraps it in ctypes): never raises, never asks to
        return early (the instance was created with earlyReturnAllowed = false)."""
        self.calls += 1
        if not (set_requested and self._armed) or self._failure is not None:
            return
        try:
            dt, u0, rate, values = time - self._start, self._u0, self.rate, self._values
            for i in range(self._n):
                values[i] = u0[i] + dt * rate[i]
            self._set_values(values)
            self.sets += 1
        except BaseException as exc:  # noqa: BLE001 -- nothing may escape into ctypes (module docstring)
            self._failure = (time, exc)
