"""One FMU instance driven through fmpy's FMU2Slave, behind the coupling's Subsystem interface.

Every FMI call's status is checked; a failed call raises :class:`~wheelrail.errors.FMUError`
with the message the FMU logged.  The hot calls (setReal of the input, getReal of outputs,
doStep) go to the raw C functions with preallocated ctypes arrays (fmpy's checked wrappers
cost ~7 us per call).
"""
from __future__ import annotations

import ctypes
import logging
import shutil
from pathlib import Path
from typing import Any, Mapping, Sequence

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)

from ..errors import FMUError

log = logging.getLogger(__name__)


class FMUSubsystem:
    """One FMU instance behind the :class:`~wheelrail.cosim.subsystem.Subsystem` interface."""

    def __init__(
        self,
        path: str | Path,
        input_names: Sequence[str],
        parameters: Mapping[str, Any],
        instance_name: str | None = None,
        stop_time: float | None = None,
    ) -> None:
        self.path = Path(path)
        md = read_model_description(str(self.path))
        self.name = instance_name or md.coSimulation.modelIdentifier
        self.input_names = tuple(input_names)
        self._vars = {v.name: v for v in md.modelVariables}
        self._messages: list[str] = []
        self._unzipdir = extract(str(self.path))
        self._callbacks = self._make_callbacks()
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._call(self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
        self._instantiated = True
        self._call(self.fmu.setupExperiment, startTime=0.0, stopTime=stop_time)
        self._call(self.fmu.enterInitializationMode)
        for name, value in parameters.items():
            self._set_parameter(name, value)
        # fast paths: the raw C functions (fmpy's checked wrappers cost ~7 us per call) and
        # preallocated ctypes arrays; every status is still checked here
        raw = self.fmu._functions
        self._c = self.fmu.component
        self._set_real, self._get_real = raw["fmi2SetReal"], raw["fmi2GetReal"]
        self._do_step = raw["fmi2DoStep"]
        n_in = len(self.input_names)
        self._n_in = n_in
        self._in_vr = (fmi2ValueReference * n_in)(*(self._vr(name) for name in self.input_names))
        self._in_val = (fmi2Real * n_in)()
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
        libc = ctypes.CDLL(None)
        libc.calloc.restype = ctypes.c_void_p
        libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
        libc.free.argtypes = [ctypes.c_void_p]
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(libc.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(libc.free)
        self._logger_ref = logger
        return cb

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
            raise FMUError(f"{self.name}: the inputs must be {self._n_in} number{plural}, got {list(values)!r}") from None
        if self._set_real(self._c, self._in_vr, self._n_in, self._in_val) > 1:
            raise FMUError(f"{self.name}: {self._messages[-1] if self._messages else 'setReal failed'}")

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        key = tuple(names)
        cached = self._out_cache.get(key)
        if cached is None:
            vr = (fmi2ValueReference * len(key))(*(self._vr(n) for n in key))
            cached = (vr, (fmi2Real * len(key))())
            self._out_cache[key] = cached
        vr, val = cached
        if self._get_real(self._c, vr, len(key), val) > 1:
            raise FMUError(f"{self.name}: {self._messages[-1] if self._messages else 'getReal failed'}")
        return list(val)

    def start(self) -> None:
        self._call(self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        if self._do_step(self._c, t, h, 1) > 1:
            raise FMUError(f"{self.name}: doStep({t}, {h}) failed: {self._messages[-1] if self._messages else ''}")

    def get_state(self) -> Any:
        return self._call(self.fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        self._call(self.fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        self._call(self.fmu.freeFMUstate, state)

    def terminate(self) -> None:
        if not self._instantiated:
            return
        self._instantiated = False
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self._unzipdir, ignore_errors=True)
