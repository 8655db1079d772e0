"""One FMU instance driven through fmpy's FMU2Slave, behind the coupling's Subsystem interface.

Each FMU is read from one extracted copy (:class:`ExtractedFMU`): extracted once into a
private folder, its modelDescription parsed from there, once, by fmpy's
``read_model_description``; the checks before a run and the instance use that one copy, so
a file replaced meanwhile (another process's build) cannot mix two FMUs.

Every FMI call's status is checked, through fmpy's public API only: a failed call raises
:class:`~wheelrail.errors.FMUError` with the message the FMU logged; an fmi2Discard from
doStep (a step the FMU did not take, its state unchanged) raises
:class:`~wheelrail.errors.StepRefused`.  The hot calls (setReal of the inputs, getReal of
outputs, doStep) go to FMU2Slave's ``fmi2*`` methods with preallocated ctypes arrays
(its list-converting wrappers cost ~7 us per call).
"""
from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Integer,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
)

from ..errors import FMUError, StepRefused

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExtractedFMU:
    """An FMU file extracted once: ``folder`` (private, removed by :meth:`remove` or by the
    :class:`FMUSubsystem` that takes it) and ``md``, fmpy's ModelDescription read from it."""

    path: Path
    folder: Path
    md: Any

    @classmethod
    def open(cls, path: str | Path) -> "ExtractedFMU":
        folder = Path(extract(str(path)))
        try:
            return cls(Path(path), folder, read_model_description(str(folder)))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


class FMUSubsystem:
    """One FMU instance behind the :class:`~wheelrail.cosim.subsystem.Subsystem` interface."""

    def __init__(
        self,
        fmu: ExtractedFMU | str | Path,
        input_names: Sequence[str],
        parameters: Mapping[str, Any],
        instance_name: str | None = None,
        stop_time: float | None = None,
    ) -> None:
        """``fmu``: an :class:`ExtractedFMU`, which this instance then owns (its folder goes
        with :meth:`terminate`), or an FMU file, extracted here."""
        self._files = fmu if isinstance(fmu, ExtractedFMU) else ExtractedFMU.open(fmu)
        self._instantiated = False
        try:
            self._open(parameters, input_names, instance_name, stop_time)
        except BaseException:
            self.terminate()
            raise

    def _open(self, parameters: Mapping[str, Any], input_names: Sequence[str], instance_name: str | None,
              stop_time: float | None) -> None:
        md = self._files.md
        self.path = self._files.path
        self.name = instance_name or md.coSimulation.modelIdentifier
        self.input_names = tuple(input_names)
        self._vars = {v.name: v for v in md.modelVariables}
        self._messages: list[str] = []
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
        # fast paths: FMU2Slave's fmi2* methods (its list-converting wrappers cost ~7 us per
        # call) on preallocated ctypes arrays; fmpy checks every status
        self._c = self.fmu.component
        self._set_real, self._get_real = self.fmu.fmi2SetReal, self.fmu.fmi2GetReal
        self._do_step = self.fmu.fmi2DoStep
        n_in = len(self.input_names)
        self._n_in = n_in
        self._in_vr = (fmi2ValueReference * n_in)(*(self._vr(name) for name in self.input_names))
        self._in_val = (fmi2Real * n_in)()
        self._der_order, self._der_val = (fmi2Integer * n_in)(*([1] * n_in)), (fmi2Real * n_in)()  # input rates
        self._out_cache: dict[tuple[str, ...], tuple[Any, Any]] = {}

    # -- helpers ---------------------------------------------------------------------
    def _make_callbacks(self) -> fmi2CallbackFunctions:
        messages = self._messages

        def logger(component, instance, status, category, message):  # noqa: ANN001
            text = message.decode("utf-8", "replace") if message else ""
            messages.append(text)
            (log.warning if status >= 1 else log.debug)("%s: %s", self.name, text)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory  # fmpy's own memory functions
        cb.freeMemory = defaultCallbacks.freeMemory
        self._logger_ref = logger
        return cb

    def _last(self, default: str) -> str:
        return self._messages[-1] if self._messages else default

    def _call(self, fn, *args, **kwargs):  # noqa: ANN001
        try:
            return fn(*args, **kwargs)
        except FMICallException as exc:
            detail = self._messages[-1] if self._messages else str(exc)
            raise FMUError(f"{self.name}: {detail}") from None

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
        try:
            self._set_real(self._c, self._in_vr, self._n_in, self._in_val)
        except FMICallException:
            raise FMUError(f"{self.name}: {self._last('setReal failed')}") from None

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
            vr = (fmi2ValueReference * len(key))(*(self._vr(n) for n in key))
            cached = (vr, (fmi2Real * len(key))())
            self._out_cache[key] = cached
        vr, val = cached
        try:
            self._get_real(self._c, vr, len(key), val)
        except FMICallException:
            raise FMUError(f"{self.name}: {self._last('getReal failed')}") from None
        return list(val)

    def start(self) -> None:
        self._call(self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """One doStep; fmi2Discard (the step not taken, the FMU still at ``t``) raises
        StepRefused, any other failure FMUError."""
        try:
            self._do_step(self._c, t, h, fmi2True)
        except FMICallException as exc:
            if exc.status == fmi2Discard:
                raise StepRefused(f"{self.name}: doStep({t}, {h}) refused: {self._last('fmi2Discard')}") from None
            raise FMUError(f"{self.name}: doStep({t}, {h}) failed: {self._last('')}") from None

    def get_state(self) -> Any:
        return self._call(self.fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        self._call(self.fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        self._call(self.fmu.freeFMUstate, state)

    def terminate(self) -> None:
        """End the instance (if any), free it and remove the extracted folder; idempotent."""
        if self._instantiated:
            self._instantiated = False
            try:
                self.fmu.terminate()
            except FMICallException:
                pass
            self.fmu.freeInstance()
        self._files.remove()
