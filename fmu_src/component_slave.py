"""A pythonfmu slave around one :class:`wheelrail.cosim.component.SampledComponent`.

Subclasses give the variable table and ``make_component(values)``, which validates the
parameters through the model and physics and builds the component.  The inputs are the
table's input variables, in order (one per contact).  Everything FMI-specific lives here:

* Parameters are stored until initialisation ends; ``exit_initialization_mode`` builds the
  physics.  Statuses follow FMI 2.0 under wheelrail's native binary (fmu_src.native, which
  sets ``native_statuses`` on the slave): an invalid parameter is fmi2Error from
  exitInitializationMode; setting an output, a step size that is not finite and > 0, or a
  doStep at another time than the FMU's (time going backwards or skipping ahead: the time
  after a state restore is the restored one) is fmi2Error; a step that is not taken but can
  be retried -- a non-finite input, outputs that would not be finite (an overflowing step),
  a step the component refuses (:class:`wheelrail.errors.StepRefused`) -- is fmi2Discard,
  the FMU staying at t.  Every refusal is logged with its
  reason.  Under pythonfmu 0.7's own binary (the fallback where no C compiler exists), which
  ignores returned statuses but do_step's, the errors are logged, and every later doStep is
  refused with fmi2Discard: the closest honest report it allows.
* Outputs are computed from the component on demand, so in "sample" mode fmi2GetReal after
  fmi2SetReal of an input returns the updated outputs.
* FMU state = parameter/input values, the time + the component's own state (deep copies),
  so restoring it reproduces the continuation bit for bit.  Serialised with pickle.
"""
from __future__ import annotations

import math
import pickle
from typing import Any, Mapping, Sequence

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from wheelrail.cosim.component import SampledComponent
from wheelrail.errors import ScenarioError, StepRefused
from wheelrail.model.fmu_variables import CALCULATED, INPUT, OUTPUT, PARAMETER, Value, Var
from wheelrail.model.scenario import Scenario

_CAUSALITY = {PARAMETER: Fmi2Causality.parameter, INPUT: Fmi2Causality.input, OUTPUT: Fmi2Causality.output,
              CALCULATED: Fmi2Causality.calculatedParameter}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "discrete": Fmi2Variability.discrete,
    "continuous": Fmi2Variability.continuous,
}
#: Relative and absolute slack of the doStep time check (the host's round-off of t).
_TIME_RTOL, _TIME_ATOL = 1e-9, 1e-12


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


def scenario_default_experiment() -> DefaultExperiment:
    """The DefaultExperiment of Track.fmu and Vehicle.fmu: the default scenario's step and
    end time (:class:`~wheelrail.model.scenario.Scenario`, their one home)."""
    run = Scenario().to_dict()
    return DefaultExperiment(start_time=0.0, stop_time=run["tend"], step_size=run["step"])


class ComponentSlave(Fmi2Slave):
    """Base of the Track, Vehicle and WheelRail slaves (see the module docstring)."""

    def __init__(self, table: Sequence[Var], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._table = tuple(table)
        self._inputs = tuple(v.name for v in self._table if v.causality == INPUT)
        self._outputs = tuple(v.name for v in self._table if v.causality == OUTPUT)
        self._values: dict[str, Value] = {v.name: v.default for v in table if v.causality != OUTPUT}
        self._component: SampledComponent | None = None
        self._initialised = False  # exit_initialization_mode has run
        self._error: str | None = None  # why initialisation failed
        self._time: float | None = None  # the FMU's time (None: not started)
        self._status = Fmi2Status.ok  # of the current setter call
        self._provisional_cache: tuple[tuple, SampledComponent | None] | None = None
        self._inputs_changed: bool | None = False  # None or True: inside set_real (see there)
        self._real_outputs: dict[int, str] = {}  # value reference -> name of each Real output
        self._real_inputs: dict[int, str] = {}  # and of each Real input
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
            for end in ("`", "["):  # `c_vehicle` and its elements `c_vehicle[1]`
                text = text.replace(f"scenario key `{key}{end}", f"parameter `{name}{end}")
                text = text.replace(f"`{key}{end}", f"`{name}{end}")
        return text

    # -- statuses ---------------------------------------------------------------------
    @property
    def _honoured(self) -> bool:
        """Whether the native binary reports the statuses this slave returns."""
        return bool(getattr(self, "native_statuses", False))

    def _refuse(self, message: str, status: Fmi2Status = Fmi2Status.error) -> Fmi2Status | bool:
        """Log why a call is refused; its status (native binary) or False (fmi2Discard)."""
        self.log(message, status)
        return status if self._honoured else False

    # -- registration -----------------------------------------------------------------
    def _register(self, var: Var) -> None:
        kind = String if var.is_string else Boolean if var.is_boolean else Integer if var.is_integer else Real
        if var.causality == OUTPUT:
            integer = var.is_integer or var.is_boolean
            getter, setter = (lambda: self._output(var.name, integer)), (lambda value: self._refuse_set(var))
        elif var.causality == CALCULATED:
            getter, setter = (lambda: self._values[var.name]), (lambda value: self._refuse_set(var))
        else:
            getter, setter = (lambda: self._values[var.name]), (lambda value: self._set(var, value))
        registered = kind(
            var.name,
            causality=_CAUSALITY[var.causality],
            variability=_VARIABILITY[var.variability],
            description=var.description,
            getter=getter,
            setter=setter,
        )
        self.register_variable(registered)
        if kind is Real and var.causality in (OUTPUT, INPUT):
            table = self._real_outputs if var.causality == OUTPUT else self._real_inputs
            table[registered.value_reference] = var.name

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        # Once initialised, read the component's outputs once for all the Real outputs asked
        # for (the values _output gives one by one); anything else goes variable by variable.
        component, names = self._component, self._real_outputs
        if component is not None and all(vr in names for vr in vrs):
            try:
                out = component.outputs()
            except ValueError:  # _output knows which refusals become NaN
                return super().get_real(vrs)
            return [float(out[names[vr]]) for vr in vrs]
        return super().get_real(vrs)

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> Fmi2Status:
        self._status = Fmi2Status.ok
        inputs, component = self._real_inputs, self._component
        if vrs and component is not None and all(vr in inputs for vr in vrs):  # inputs only: what _set does
            for vr, value in zip(vrs, values):
                self._values[inputs[vr]] = value
            component.set_input(self._input_value())
            return self._status
        self._inputs_changed = None  # collect: the component gets the inputs once, after all of them
        try:
            super().set_real(vrs, values)
        finally:
            changed, self._inputs_changed = self._inputs_changed, False
            if changed and self._component is not None:
                self._component.set_input(self._input_value())
        return self._status

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> Fmi2Status:
        self._status = Fmi2Status.ok
        super().set_integer(vrs, values)
        return self._status

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> Fmi2Status:
        self._status = Fmi2Status.ok
        super().set_boolean(vrs, values)
        return self._status

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> Fmi2Status:
        self._status = Fmi2Status.ok
        super().set_string(vrs, values)
        return self._status

    def _input_value(self) -> Value | tuple:
        if len(self._inputs) == 1:
            return self._values[self._inputs[0]]
        return tuple(self._values[name] for name in self._inputs)

    def _set(self, var: Var, value: Value) -> None:
        if var.causality == PARAMETER and self._initialised:
            self.log(
                f"`{var.name}` is a fixed parameter: set it before initialisation ends; "
                f"{value!r} ignored, {self._values[var.name]!r} kept",
                Fmi2Status.warning,
            )
            self._status = max(self._status, Fmi2Status.warning)
            return
        self._values[var.name] = value
        if var.causality == INPUT and self._component is not None:
            if self._inputs_changed is False:  # a single value (not in set_real)
                self._component.set_input(self._input_value())
            else:
                self._inputs_changed = True

    def _refuse_set(self, var: Var) -> None:
        # without a setter pythonfmu would raise (a TypeError that names nothing)
        what = "an output" if var.causality == OUTPUT else "a calculated parameter"
        self.log(f"`{var.name}` is {what} and cannot be set; ignored", Fmi2Status.error)
        self._status = Fmi2Status.error

    def _output(self, name: str, integer: bool = False) -> float | int:
        component = self._component
        if component is None and not self._initialised:
            component = self._provisional()  # initialisation mode: from the current values
        if component is None:  # nothing computed (invalid parameters); an Integer has no NaN
            return 0 if integer else math.nan
        try:
            return component.outputs()[name]
        except ValueError:  # a component may refuse a non-finite input, as doStep does (fmi2Discard)
            if all(math.isfinite(self._values[n]) for n in self._inputs):
                raise
            return 0 if integer else math.nan

    def _provisional(self) -> SampledComponent | None:
        key = tuple(self._values.items())  # built once per set of values, not per output read
        if self._provisional_cache is None or self._provisional_cache[0] != key:
            try:
                component = self.make_component(self._values)
                component.set_input(self._input_value())
            except ValueError:
                component = None
            self._provisional_cache = (key, component)
        return self._provisional_cache[1]

    # -- FMI life cycle -----------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):  # noqa: ANN001
        self._time = float(start_time)

    def exit_initialization_mode(self) -> Fmi2Status | None:
        self._initialised = True
        try:
            component = self.make_component(self._values)
        except ValueError as exc:
            self._error = self.explain(exc)
            self.log(f"invalid parameter: {self._error}", Fmi2Status.error)
            return Fmi2Status.error
        component.set_input(self._input_value())
        component.start()
        self._component = component
        self._provisional_cache = None
        if self._time is None:
            self._time = 0.0
        return None

    def do_step(self, current_time: float, step_size: float) -> Fmi2Status | bool:
        if self._component is None:
            why = self._error or "initialisation has not ended (call fmi2ExitInitializationMode)"
            return self._refuse(f"doStep refused: {why}")
        for name in self._inputs:
            u = self._values[name]
            if not math.isfinite(u):
                return self._refuse(f"doStep refused: input `{name}` must be finite, got {u!r}", Fmi2Status.discard)
        if not (math.isfinite(step_size) and step_size > 0.0):
            return self._refuse(f"doStep refused: the step size must be finite and > 0 s, got {step_size!r}")
        if self._time is not None and not math.isclose(current_time, self._time, rel_tol=_TIME_RTOL,
                                                       abs_tol=_TIME_ATOL):
            return self._refuse(
                f"doStep refused: from t = {current_time!r} s, but the FMU is at t = {self._time!r} s "
                "(time may not go backwards or skip ahead; restore an FMU state to go back)"
            )
        saved = self._component.checkpoint()
        try:
            self._component.do_step(current_time, step_size)
            outputs = self._component.outputs()
        except StepRefused as exc:
            self._component.restore(saved)
            return self._refuse(f"doStep refused: {exc}", Fmi2Status.discard)
        except (ArithmeticError, ValueError) as exc:
            self._component.restore(saved)
            return self._refuse(f"doStep failed at t = {current_time!r} s: {type(exc).__name__}: {exc}")
        values = [outputs.get(name, 0.0) for name in self._outputs]
        try:
            finite = all(map(math.isfinite, values))
        except OverflowError:  # an Integer output too large for a float: it is finite
            finite = False
        bad = [] if finite else [name for name, value in zip(self._outputs, values) if not _finite(value)]
        if bad:
            self._component.restore(saved)
            return self._refuse(
                f"doStep({current_time!r}, {step_size!r}) refused: the outputs {', '.join(bad)} would not be "
                "finite (the step overflows); the FMU stays at t", Fmi2Status.discard,
            )
        self._time = current_time + step_size
        return True

    # -- FMU state ------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        component = self._component
        return {
            "values": dict(self._values),
            "initialised": self._initialised,
            "error": self._error,
            "time": self._time,
            "component": None if component is None else component.get_state(),
        }

    def _set_fmu_state(self, state: Mapping[str, Any]) -> None:
        params_changed = any(
            state["values"][v.name] != self._values[v.name] for v in self._table if v.causality == PARAMETER
        )
        self._values = dict(state["values"])
        self._initialised, self._error, self._time = state["initialised"], state["error"], state["time"]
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


def _finite(value: Any) -> bool:
    return isinstance(value, (int, bool)) or math.isfinite(value)
