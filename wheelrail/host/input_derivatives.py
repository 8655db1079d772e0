"""The rate of a vehicle FMU's rail inputs over a step, for FMUs that can interpolate their inputs.

A vehicle FMU that holds its input u_rail over each step (standard FMI semantics) makes the
coupling first order in the step: over [t, t + h] it sees u(t), off by u'(t) (t' - t).  One that
can take more (:func:`interpolates_inputs`) gets the input's rate too and sees
u(t) + (t' - t) du/dt over the step:

* FMI 2.0: it declares ``canInterpolateInputs="true"``; the rate is set before the step by
  ``fmi2SetRealInputDerivatives`` (order 1) and the FMU evaluates the line itself;
* FMI 3.0 (which has no input derivatives): it declares ``providesIntermediateUpdate="true"`` and
  its rail inputs ``intermediateUpdate="true"``; inside fmi3DoStep it calls the importer's
  fmi3IntermediateUpdateCallback and, where it requests a set at t', the master sets the line's
  value u(t) + (t' - t) du/dt by fmi3SetFloat64 (:mod:`wheelrail.host.intermediate_update`).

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
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Sequence

from .fmi_instance import is_fmi3
from .variables import NameProblem, element

#: What the run's summary says about how the vehicle FMU takes its rail input over a step.
HELD, INTERPOLATED, STEP_END = "held", "interpolated", "step-end"

#: The observed order in the communication step of the coupling with each (Richardson's p):
#: held inputs give 1; interpolated 2; a step-end FMU's own interpolation is unknown to the
#: master, so 1, the cautious choice (it overestimates a second-order error by at most 3x).
COUPLING_ORDER = {HELD: 1, INTERPOLATED: 2, STEP_END: 1}


def input_treatment(can_interpolate: bool, sample: bool) -> str:
    """How the FMU takes its input over a step: :data:`HELD`, :data:`INTERPOLATED` (standard
    semantics and :func:`interpolates_inputs`) or :data:`STEP_END` (input_semantics = "step-end")."""
    if not sample:
        return STEP_END
    return INTERPOLATED if can_interpolate else HELD


def intermediate_inputs(fmu: str | Path) -> frozenset[str]:
    """The input variables that an FMI 3.0 FMU (file or extracted folder) declares
    ``intermediateUpdate="true"``: read from its modelDescription.xml (fmpy 0.3.32 does not keep
    that attribute)."""
    path = Path(fmu)
    if path.is_dir():
        text = (path / "modelDescription.xml").read_bytes()
    else:
        with zipfile.ZipFile(path) as z:
            text = z.read("modelDescription.xml")
    variables = ET.fromstring(text).find("ModelVariables")
    return frozenset(v.get("name", "") for v in (variables if variables is not None else ())
                     if v.get("causality") == "input" and v.get("intermediateUpdate") in ("true", "1"))


def interpolates_inputs(md: Any, fmu: str | Path, input_names: Sequence[str]) -> bool:
    """Whether the FMU (fmpy's ModelDescription ``md`` of the file or folder ``fmu``) takes its
    inputs ``input_names`` (its names; FMI 3.0: scalars or array elements) with their rate over a
    step: FMI 2.0 ``canInterpolateInputs``; FMI 3.0 ``providesIntermediateUpdate`` with each of
    those inputs an intermediateUpdate variable."""
    cs = md.coSimulation
    if not is_fmi3(md):
        return bool(getattr(cs, "canInterpolateInputs", False))
    if not getattr(cs, "providesIntermediateUpdate", False):
        return False
    variables = {v.name: v for v in md.modelVariables}
    try:
        names = {element(variables, name).variable.name for name in input_names}
    except NameProblem:
        return False
    return bool(names) and names <= intermediate_inputs(fmu)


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
