"""One FMU instance driven through fmpy's FMU2Slave, behind the coupling's Subsystem interface.

Each FMU is read from one extracted copy (:class:`ExtractedFMU`): extracted once into a
private folder, its modelDescription parsed from there, once, by fmpy's
``read_model_description``; the checks before a run and the instance use that one copy, so
a file replaced meanwhile (another process's build) cannot mix two FMUs.

Every FMI call's status is checked: a failed call raises :class:`~wheelrail.errors.FMUError`
with the message the FMU logged; an fmi2Discard from doStep (a step the FMU did not take, its
state unchanged) raises :class:`~wheelrail.errors.StepRefused`.  The FMU is loaded and driven
through fmpy's public API (FMU2Slave), but for the hot calls (setReal of the inputs, getReal of
outputs, doStep): those go to the library's functions from blocks of their arguments made once
(:mod:`wheelrail.host.hot_calls`; FMU2Slave's list-converting wrappers cost ~7 us per call).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from ..errors import FMUError
from .fmi_instance import WARNING, ExtractedFMU, FMIInstance
from .hot_calls import array_call, step_call

__all__ = ["ExtractedFMU", "FMUSubsystem"]


class FMUSubsystem(FMIInstance):
    """One FMI 2.0 FMU instance behind the :class:`~wheelrail.cosim.subsystem.Subsystem` interface
    (``fmu``: an :class:`ExtractedFMU`, which it then owns, or an FMU file)."""

    PREFIX = "fmi2"

    def _open(self, parameters: Mapping[str, Any], input_names: Sequence[str], instance_name: str | None,
              stop_time: float | None) -> None:
        md = self._files.md
        self._callbacks = self._make_callbacks()
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(self._files.folder),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:  # fmpy raises a plain Exception for a NULL instance
            self.fmu.freeLibrary()
            raise FMUError(f"{self.name}: {self._last('fmi2Instantiate failed')}") from None
        self._instantiated = True
        self._call(self.fmu.setupExperiment, startTime=0.0, stopTime=stop_time)
        self._call(self.fmu.enterInitializationMode)
        for name, value in parameters.items():
            self._set_parameter(name, value)
        # the hot calls: from blocks of their arguments made once (module docstring), statuses checked here
        self._c = self.fmu.component
        n_in = len(self.input_names)
        self._n_in = n_in
        self._in_vr = (fmi2ValueReference * n_in)(*(self._vr(name) for name in self.input_names))
        self._in_val = (fmi2Real * n_in)()
        self._set_inputs = array_call(self.fmu, "fmi2SetReal", self._in_vr, self._in_val, n_in)
        self._step_block, self._step = step_call(self.fmu, fmi3=False)
        self._der_order, self._der_val = (fmi2Integer * n_in)(*([1] * n_in)), (fmi2Real * n_in)()  # input rates
        self._out_cache: dict[tuple[str, ...], tuple[Any, ...]] = {}

    # -- helpers ---------------------------------------------------------------------
    def _make_callbacks(self) -> fmi2CallbackFunctions:
        def logger(component, instance, status, category, message):  # noqa: ANN001
            self._record(status, message)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory  # fmpy's own memory functions
        cb.freeMemory = defaultCallbacks.freeMemory
        self._logger_ref = logger
        return cb

    def _vr(self, name: str) -> int:
        try:
            return self._vars[name].valueReference
        except KeyError:
            raise FMUError(f"{self.name}: the FMU has no variable `{name}`") from None

    def _set_parameter(self, name: str, value: Any) -> None:
        var = self._vars.get(name)
        if var is None:
            raise FMUError(f"{self.name}: the FMU has no parameter `{name}`")
        vr = [var.valueReference]
        setter = {
            "Real": self.fmu.setReal,
            "Integer": self.fmu.setInteger,
            "Boolean": self.fmu.setBoolean,
            "String": self.fmu.setString,
        }[var.type]
        self._call(setter, vr, [value])

    # -- Subsystem -------------------------------------------------------------------
    def set_inputs(self, values: Sequence[float]) -> None:
        try:
            self._in_val[:] = values
        except (TypeError, ValueError):
            plural = "s" if self._n_in != 1 else ""
            raise FMUError(
                f"{self.name}: the inputs must be {self._n_in} number{plural}, got {list(values)!r}") from None
        self._failed(self._set_inputs(), "SetReal")

    def set_input_derivatives(self, values: Sequence[float]) -> None:
        """The first time derivatives of the inputs (``input_names``, their units per second)
        over the next step, by fmi2SetRealInputDerivatives (order 1): for an FMU that declares
        canInterpolateInputs (:mod:`wheelrail.host.input_derivatives`)."""
        self._der_val[:] = values
        try:
            self.fmu.fmi2SetRealInputDerivatives(self._c, self._in_vr, self._n_in, self._der_order, self._der_val)
        except FMICallException:
            raise FMUError(f"{self.name}: {self._last('setRealInputDerivatives failed')}") from None

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        key = tuple(names)
        cached = self._out_cache.get(key)
        if cached is None:
            vr, val = (fmi2ValueReference * len(key))(*(self._vr(n) for n in key)), (fmi2Real * len(key))()
            cached = self._out_cache[key] = (array_call(self.fmu, "fmi2GetReal", vr, val, len(key)), val)
        get, val = cached
        self._failed(get(), "GetReal")
        return list(val)

    def start(self) -> None:
        self._call(self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """One doStep; fmi2Discard (the step not taken, the FMU still at ``t``) raises
        StepRefused, any other failure FMUError."""
        block = self._step_block
        block.t, block.h = t, h
        status = self._step()
        if status > WARNING:
            raise self._step_failed(status, t, h)

    def get_state(self) -> Any:
        return self._call(self.fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        self._call(self.fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        self._call(self.fmu.freeFMUstate, state)
