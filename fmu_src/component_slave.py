"""A pythonfmu slave around one :class:`wheelrail.cosim.component.SampledComponent`.

Subclasses give the variable table, the name of the single input, and
``make_component(values)``, which validates the parameters through the physics dataclasses
and builds the component.  Everything FMI-specific lives here:

* Parameters are stored until initialisation ends; ``exit_initialization_mode`` builds the
  physics.  A ``ValueError`` from the physics is logged with status fmi2Error and every
  later ``doStep`` is refused (pythonfmu 0.7 turns any Python exception into fmi2Fatal and
  ignores return values other than ``do_step``'s, so this is the closest honest report;
  ``do_step`` returning False gives fmi2Discard).  A component may refuse one step by
  raising :class:`wheelrail.errors.StepRefused` (logged as an error, fmi2Discard).
* Outputs are computed from the component on demand, so in "sample" mode fmi2GetReal after
  fmi2SetReal of the input returns the updated outputs.
* FMU state = parameter/input values + the component's own state (deep copies), so
  restoring it reproduces the continuation bit for bit.  Serialised with pickle.
"""
from __future__ import annotations

import math
import pickle
from typing import Any, Mapping, Sequence

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from wheelrail.cosim.component import SampledComponent
from wheelrail.errors import ScenarioError, StepRefused
from wheelrail.model.fmu_variables import INPUT, OUTPUT, PARAMETER, Value, Var

_CAUSALITY = {PARAMETER: Fmi2Causality.parameter, INPUT: Fmi2Causality.input, OUTPUT: Fmi2Causality.output}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "discrete": Fmi2Variability.discrete,
    "continuous": Fmi2Variability.continuous,
}


def input_semantics(name: str) -> str:
    """The FMU description's account of how input ``name`` is treated over a step."""
    return (
        "Input over a step (parameter input_mode): "
        f'"sample" (default, standard FMI): the {name} set at communication point t is the value '
        f"at t; doStep(t, h) accepts the state at t and holds {name} until a new value is set at "
        f"t + h, which re-evaluates the step to t + h with {name} interpolated linearly from its "
        f"value at t, so outputs read after setting {name} follow it (direct feedthrough: a master "
        "may solve the algebraic loop at each communication point). "
        f'"step-end": the {name} set before doStep(t, h) is the value at t + h, interpolated '
        "linearly from the previous accepted value over the step; outputs change only in doStep "
        "(for masters that iterate whole steps with rollback). Both give the same trajectory when "
        "the master makes inputs and outputs agree."
    )


class ComponentSlave(Fmi2Slave):
    """Base of the Track and Vehicle slaves (see the module docstring)."""

    input_name: str = ""

    def __init__(self, table: Sequence[Var], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._table = tuple(table)
        self._values: dict[str, Value] = {v.name: v.default for v in table if v.causality != OUTPUT}
        self._component: SampledComponent | None = None
        self._initialised = False  # exit_initialization_mode has run
        self._error: str | None = None  # why initialisation failed
        self._provisional_cache: tuple[tuple, SampledComponent | None] | None = None
        for var in self._table:
            self._register(var)

    # -- to be provided by the FMU --------------------------------------------------
    def make_component(self, values: Mapping[str, Value]) -> SampledComponent:
        """Validate ``values`` (ValueError naming the parameter) and build the component."""
        raise NotImplementedError

    def explain(self, exc: ValueError) -> str:
        """The message of an invalid-parameter error in this FMU's own names: a scenario
        key becomes the parameter that carries it (e.g. `track_hold` -> `hold`)."""
        text = str(exc)
        key = getattr(exc, "key", None)
        if isinstance(exc, ScenarioError) and key is not None:
            names = [v.name for v in self._table if v.key == key and v.causality == PARAMETER]
            name = names[0].partition("[")[0] if names else key
            text = text.replace(f"scenario key `{key}`", f"parameter `{name}`").replace(f"`{key}`", f"`{name}`")
        return text

    # -- registration ---------------------------------------------------------------
    def _register(self, var: Var) -> None:
        kind = String if var.is_string else Boolean if var.is_boolean else Integer if var.is_integer else Real
        if var.causality == OUTPUT:
            getter, setter = (lambda: self._output(var.name)), (lambda value: self._refuse_set(var))
        else:
            getter, setter = (lambda: self._values[var.name]), (lambda value: self._set(var, value))
        self.register_variable(
            kind(
                var.name,
                causality=_CAUSALITY[var.causality],
                variability=_VARIABILITY[var.variability],
                description=var.description,
                getter=getter,
                setter=setter,
            )
        )

    def _set(self, var: Var, value: Value) -> None:
        if var.causality == PARAMETER and self._initialised:
            self.log(
                f"`{var.name}` is a fixed parameter: set it before initialisation ends; "
                f"{value!r} ignored, {self._values[var.name]!r} kept",
                Fmi2Status.warning,
            )
            return
        self._values[var.name] = value
        if var.causality == INPUT and self._component is not None:
            self._component.set_input(value)

    def _refuse_set(self, var: Var) -> None:
        # without a setter pythonfmu would raise, i.e. return fmi2Fatal
        self.log(f"`{var.name}` is an output and cannot be set; ignored", Fmi2Status.error)

    def _output(self, name: str) -> float:
        component = self._component
        if component is None and not self._initialised:
            component = self._provisional()  # initialisation mode: from the current values
        if component is None:
            return math.nan
        return component.outputs()[name]

    def _provisional(self) -> SampledComponent | None:
        key = tuple(self._values.items())  # built once per set of values, not per output read
        if self._provisional_cache is None or self._provisional_cache[0] != key:
            try:
                component = self.make_component(self._values)
                component.set_input(self._values[self.input_name])
            except ValueError:
                component = None
            self._provisional_cache = (key, component)
        return self._provisional_cache[1]

    # -- FMI life cycle -------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        self._initialised = True
        try:
            component = self.make_component(self._values)
        except ValueError as exc:
            self._error = self.explain(exc)
            self.log(f"invalid parameter: {self._error}", Fmi2Status.error)
            return
        component.set_input(self._values[self.input_name])
        component.start()
        self._component = component
        self._provisional_cache = None

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._component is None:
            why = self._error or "initialisation has not ended (call fmi2ExitInitializationMode)"
            self.log(f"doStep refused: {why}", Fmi2Status.error)
            return False
        u = self._values[self.input_name]
        if not math.isfinite(u):
            self.log(f"doStep refused: input `{self.input_name}` must be finite, got {u!r}", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep refused: the step size must be finite and > 0 s, got {step_size!r}", Fmi2Status.error)
            return False
        try:
            self._component.do_step(current_time, step_size)
        except StepRefused as exc:
            self.log(f"doStep refused: {exc}", Fmi2Status.error)
            return False
        return True

    # -- FMU state ------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        component = self._component
        return {
            "values": dict(self._values),
            "initialised": self._initialised,
            "error": self._error,
            "component": None if component is None else component.get_state(),
        }

    def _set_fmu_state(self, state: Mapping[str, Any]) -> None:
        params_changed = any(
            state["values"][v.name] != self._values[v.name] for v in self._table if v.causality == PARAMETER
        )
        self._values = dict(state["values"])
        self._initialised, self._error = state["initialised"], state["error"]
        if state["component"] is None:
            self._component = None
            return
        if self._component is None or params_changed:
            self._component = self.make_component(self._values)  # valid: it was built once
        self._component.set_state(state["component"])

    @staticmethod
    def _fmu_state_to_bytes(state: Mapping[str, Any]) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        return pickle.loads(data)
