"""One FMI 3.0 co-simulation FMU instance driven through fmpy's FMU3Slave, behind the same
Subsystem interface as the FMI 2.0 :class:`~wheelrail.host.fmpy_subsystem.FMUSubsystem`.

The master speaks FMI 2.0 names (``P``, ``P[2]``, ``u_rail[1]``, ``w[1]``); here each is a
scalar or an element of an FMI 3.0 array variable (:mod:`wheelrail.host.variables`).  A batch
of names is one fmi3SetFloat64 or fmi3GetFloat64 call over the distinct variables it touches,
on preallocated ctypes arrays, made from a block of its arguments (:mod:`wheelrail.host.hot_calls`,
as doStep: fmpy's list-converting wrappers cost microseconds per call); an array input is set
whole, so the input names must cover each input array they touch.

Statuses as for FMI 2.0 (:class:`~wheelrail.host.fmi_instance.FMIInstance`): a failed call
raises FMUError with the FMU's logged message, fmi3Discard from doStep StepRefused; a doStep
that asks to terminate the simulation is an FMUError too.  The instance runs in Step Mode
(no event mode, no early return).

An FMU that provides intermediate update, its inputs intermediateUpdate variables
(:func:`~wheelrail.host.input_derivatives.interpolates_inputs`), gets fmi3IntermediateUpdateCallback
at instantiation, with its inputs as the required intermediate variables: then
:meth:`FMU3Subsystem.set_input_derivatives` gives it the inputs' rate over the next step, FMI 3.0's
counterpart of fmi2SetRealInputDerivatives (:mod:`wheelrail.host.intermediate_update`).
"""
from __future__ import annotations

from ctypes import addressof, c_size_t, c_void_p
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3ValueReference

from ..errors import FMUError
from .fmi_instance import WARNING, FMIInstance
from .hot_calls import array_call, bare_call, step_call
from .input_derivatives import interpolates_inputs
from .intermediate_update import IntermediateInputs
from .variables import Element, NameProblem, element, whole_arrays

#: fmpy's typed setters and getters by FMI 3.0 type (an Enumeration is an Int64).
_SETTERS = {"Float64": "setFloat64", "Float32": "setFloat32", "Int8": "setInt8", "UInt8": "setUInt8",
            "Int16": "setInt16", "UInt16": "setUInt16", "Int32": "setInt32", "UInt32": "setUInt32",
            "Int64": "setInt64", "UInt64": "setUInt64", "Enumeration": "setInt64", "Boolean": "setBoolean",
            "String": "setString"}


@dataclass(frozen=True)
class _Batch:
    """One fmi3Get/SetFloat64 call for a list of names: the distinct value references, a buffer
    of all their values, and where each name's value sits in it (``identity``: in order)."""

    vr: Any
    n_vr: int
    values: Any
    n_values: int
    positions: tuple[int, ...]
    identity: bool
    vr_at: int  # the references' address, for an intermediate update's bare call

    @classmethod
    def of(cls, elements: Sequence[Element]) -> "_Batch":
        offsets: dict[int, int] = {}
        total = 0
        for e in elements:
            vr = e.variable.valueReference
            if vr not in offsets:
                offsets[vr] = total
                total += e.size
        positions = tuple(offsets[e.variable.valueReference] + (e.index or 0) for e in elements)
        vr, values = (fmi3ValueReference * len(offsets))(*offsets), (fmi3Float64 * total)()
        return cls(vr, len(offsets), values, total, positions, positions == tuple(range(total)), addressof(vr))


class FMU3Subsystem(FMIInstance):
    """One FMI 3.0 FMU instance behind the :class:`~wheelrail.cosim.subsystem.Subsystem` interface
    (``fmu``: an :class:`~wheelrail.host.fmi_instance.ExtractedFMU`, which it then owns, or a file)."""

    PREFIX = "fmi3"

    def _open(self, parameters: Mapping[str, Any], input_names: Sequence[str], instance_name: str | None,
              stop_time: float | None) -> None:
        md = self._files.md
        self.fmu = FMU3Slave(
            guid=md.guid,  # the instantiation token
            unzipDirectory=str(self._files.folder),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )

        def logger(environment, status, category, message):  # noqa: ANN001
            self._record(status, message)

        required = self._intermediate_update(md)
        try:
            self.fmu.instantiate(loggingOn=True, logMessage=logger, requiredIntermediateVariables=required,
                                 intermediateUpdate=None if self.intermediate is None else self.intermediate.callback)
        except Exception:  # fmpy raises a plain Exception for a NULL instance
            self.fmu.freeLibrary()
            raise FMUError(f"{self.name}: {self._last('fmi3InstantiateCoSimulation failed')}") from None
        self._instantiated = True
        self._call(self.fmu.enterInitializationMode, startTime=0.0, stopTime=stop_time)
        self._set_parameters(parameters)
        # the hot calls: from blocks of their arguments made once (hot_calls), statuses checked here
        self._c = self.fmu.component
        # an intermediate update's set, from the callback's own buffer (a bare prototype)
        self._set_float = bare_call(self.fmu, "fmi3SetFloat64", c_void_p, c_void_p, c_size_t, c_void_p, c_size_t)
        inputs = self._elements(self.input_names)
        why = whole_arrays(dict(zip(self.input_names, inputs)))
        if why is not None:
            raise FMUError(f"{self.name}: an array input is set whole: {why}")
        self._n_in = len(self.input_names)
        self._in = batch = _Batch.of(inputs)
        self._set_inputs = array_call(self.fmu, "fmi3SetFloat64", batch.vr, batch.values, batch.n_values)
        self._in_values, self._in_positions = batch.values, None if batch.identity else batch.positions
        if self.intermediate is not None:
            self.intermediate.bind(batch.values, batch.n_values, self._set_inputs_to)
        self._out_cache: dict[tuple[str, ...], tuple[Any, ...]] = {}
        # noSetFMUStatePriorToCurrentPoint true; eventHandlingNeeded, terminateSimulation,
        # earlyReturn and lastSuccessfulTime come back in the block
        self._step_block, self._step = step_call(self.fmu, fmi3=True)

    # -- helpers ---------------------------------------------------------------------
    def _intermediate_update(self, md: Any) -> list[int] | None:
        """Sets :attr:`intermediate`, the answers to its intermediate updates (None: the FMU takes
        no input rates); the value references of its inputs, its required intermediate variables."""
        takes = interpolates_inputs(md, self._files.folder, self.input_names)
        self.intermediate = IntermediateInputs() if takes else None
        if not takes:
            return None
        return sorted({element(self._vars, name).variable.valueReference for name in self.input_names})

    def _set_inputs_to(self, values: Any) -> None:
        """Set a buffer of the input batch's layout; FMICallException on failure."""
        batch = self._in
        status = self._set_float(self._c, batch.vr_at, batch.n_vr, addressof(values), batch.n_values)
        if status > WARNING:
            raise FMICallException(function="fmi3SetFloat64", status=status)

    def _elements(self, names: Sequence[str]) -> list[Element]:
        try:
            elements = [element(self._vars, name) for name in names]
        except NameProblem as exc:
            raise FMUError(f"{self.name}: {exc}") from None
        for name, e in zip(names, elements):
            if e.variable.type != "Float64":
                raise FMUError(f"{self.name}: `{name}` is {e.variable.type}; the coupling exchanges Float64")
        return elements

    def _set_parameters(self, parameters: Mapping[str, Any]) -> None:
        """Start values: a scalar by its setter; elements of an array (``a[2]``) by setting the
        whole array, its other elements as the FMU has them."""
        arrays: dict[str, tuple[Any, dict[int, Any]]] = {}
        for name, value in parameters.items():
            try:
                e = element(self._vars, name)
            except NameProblem:
                raise FMUError(f"{self.name}: the FMU has no parameter `{name}`") from None
            setter = getattr(self.fmu, _SETTERS.get(e.variable.type, ""), None)
            if setter is None:
                raise FMUError(f"{self.name}: parameter `{name}` is {e.variable.type}, which cannot be set here")
            if e.index is None:
                self._call(setter, [e.variable.valueReference], [value])
            else:
                arrays.setdefault(e.variable.name, (e, {}))[1][e.index] = value
        for e, values in arrays.values():
            vr = [e.variable.valueReference]
            getter = getattr(self.fmu, _SETTERS[e.variable.type].replace("set", "get", 1))
            current = list(self._call(getter, vr, e.size))
            for i, value in values.items():
                current[i] = value
            self._call(getattr(self.fmu, _SETTERS[e.variable.type]), vr, current)

    def _fill(self, buffer: Any, values: Sequence[float], what: str) -> None:
        """``values`` (one per input name) into ``buffer``, in the input batch's layout."""
        batch = self._in
        try:
            if batch.identity:
                buffer[:] = values  # ValueError unless exactly n_in values
            elif len(values) != self._n_in:
                raise ValueError
            else:
                for p, x in zip(batch.positions, values):
                    buffer[p] = x
        except (TypeError, ValueError):
            plural = "s" if self._n_in != 1 else ""
            raise FMUError(
                f"{self.name}: the {what} must be {self._n_in} number{plural}, got {list(values)!r}") from None

    def _intermediate_failed(self, failure: tuple[float, BaseException], t: float, h: float) -> BaseException:
        """The error of a doStep whose intermediate update failed at t' (an interrupt as it was)."""
        at, exc = failure
        if not isinstance(exc, Exception):
            return exc
        detail = self._last("fmi3SetFloat64 failed") if isinstance(exc, FMICallException) else \
            f"{type(exc).__name__}: {exc}"
        return FMUError(f"{self.name}: doStep({t}, {h}): setting its inputs at t = {at!r} s in "
                        f"fmi3IntermediateUpdateCallback failed: {' '.join(detail.split())}")

    # -- Subsystem -------------------------------------------------------------------
    def set_inputs(self, values: Sequence[float]) -> None:
        if self._in_positions is None:  # the usual layout: one value per element, in order
            try:
                self._in_values[:] = values
            except (TypeError, ValueError):
                self._fill(self._in_values, values, "inputs")  # raises, naming the inputs
        else:
            self._fill(self._in_values, values, "inputs")
        self._failed(self._set_inputs(), "SetFloat64")

    def set_input_derivatives(self, values: Sequence[float]) -> None:
        """The first time derivatives of the inputs (``input_names``, their units per second)
        over the next step: its set requests in intermediate updates then get u(t) + (t' - t)
        rate, u(t) the inputs set before the step (:mod:`wheelrail.host.intermediate_update`)."""
        if self.intermediate is None:
            raise FMUError(f"{self.name}: the FMU takes no input rates (FMI 3.0: providesIntermediateUpdate, "
                           "its inputs intermediateUpdate)")
        self._fill(self.intermediate.rate, values, "input rates")
        self.intermediate.arm()

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        key = tuple(names)
        cached = self._out_cache.get(key)
        if cached is None:  # the call, its values, where each name's value is in them (None: in order)
            batch = _Batch.of(self._elements(key))
            cached = self._out_cache[key] = (array_call(self.fmu, "fmi3GetFloat64", batch.vr, batch.values,
                                                        batch.n_values), batch.values,
                                             None if batch.identity else batch.positions)
        get, values, positions = cached
        self._failed(get(), "GetFloat64")
        if positions is None:
            return list(values)
        return [values[p] for p in positions]

    def start(self) -> None:
        self._call(self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """One fmi3DoStep; fmi3Discard (the step not taken, the FMU still at ``t``) raises
        StepRefused, any other failure, or a request to terminate, FMUError; so does a failed
        set in one of its intermediate updates (after doStep returns)."""
        iu, block = self.intermediate, self._step_block
        block.t, block.h = t, h
        if iu is None:
            status = self._step()
            if status > WARNING:
                raise self._step_failed(status, t, h)
        else:
            iu.begin(t)
            status = self._step()
            failure = iu.end()
            if status > WARNING:
                raise self._step_failed(status, t, h) if failure is None else self._intermediate_failed(failure, t, h)
            if failure is not None:
                raise self._intermediate_failed(failure, t, h)
        if block.terminate:
            raise FMUError(f"{self.name}: doStep({t}, {h}): the FMU asks to terminate the simulation: "
                           f"{self._last('')}")

    def get_state(self) -> Any:
        return self._call(self.fmu.getFMUState)

    def set_state(self, state: Any) -> None:
        self._call(self.fmu.setFMUState, state)

    def free_state(self, state: Any) -> None:
        self._call(self.fmu.freeFMUState, state)
