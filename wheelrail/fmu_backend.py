"""FMU backend: Track.fmu and Vehicle.fmu driven through fmpy's FMU2Slave.

Before a run, :func:`check_track_interface` and :func:`check_vehicle_interface` refuse an
FMU whose coupling variables do not fit (missing, wrong causality or type, missing or wrong
unit), with a one-line :class:`InterfaceError` naming the variable.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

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

from cosim_component import InputMode

from .scenario import Scenario

log = logging.getLogger(__name__)


class FMUError(RuntimeError):
    """An FMU call failed; the message carries what the FMU logged."""


class InterfaceError(ValueError):
    """An FMU's variables do not fit the coupling (a one-line message naming the variable)."""


#: Coupling variables: name -> (causality, unit).
TRACK_INTERFACE = {"P": ("input", "N"), "w0": ("output", "m"), "z": ("output", "m"), "u_rail": ("output", "m")}
VEHICLE_INTERFACE = {"u_rail": ("input", "m"), "P": ("output", "N")}


def _check_interface(
    md: Any, role: str, required: Mapping[str, tuple[str, str]], needs_state: bool, parameters: Iterable[str]
) -> None:
    label = f"{role} FMU {md.modelName!r}"
    variables = {v.name: v for v in md.modelVariables}
    for name, (causality, unit) in required.items():
        var = variables.get(name)
        if var is None:
            raise InterfaceError(f"{label} has no {causality} `{name}` [{unit}], which the coupling needs")
        if var.causality != causality:
            raise InterfaceError(f"{label}: `{name}` must be an {causality}, is {var.causality}")
        if var.type != "Real":
            raise InterfaceError(f"{label}: `{name}` must be Real, is {var.type}")
        if var.unit is None:
            raise InterfaceError(f"{label}: `{name}` has no unit; the coupling needs {unit!r}")
        if var.unit != unit:
            raise InterfaceError(f"{label}: `{name}` has unit {var.unit!r}; the coupling needs {unit!r}")
    for name in parameters:
        var = variables.get(name)
        if var is None or var.causality != "parameter":
            raise InterfaceError(f"{label} has no parameter `{name}`, which the scenario sets")
    if needs_state and not (md.coSimulation and md.coSimulation.canGetAndSetFMUstate):
        raise InterfaceError(f'{label} cannot get and set its state, which coupling = "iterate" needs')


def check_track_interface(model_description: Any, needs_state: bool = False, parameters: Iterable[str] = ()) -> None:
    """Refuse a track FMU without input P [N] and outputs w0, z, u_rail [m] (fmpy's
    ModelDescription), without ``parameters``, or without state save/restore if needed."""
    _check_interface(model_description, "track", TRACK_INTERFACE, needs_state, parameters)


def check_vehicle_interface(
    model_description: Any,
    n_dofs: int | None = None,
    needs_state: bool = False,
    parameters: Iterable[str] = (),
) -> None:
    """Refuse a vehicle FMU without input u_rail [m], output P [N] and, given ``n_dofs``,
    outputs w[1..n_dofs] [m]; without ``parameters``; or without state save/restore if
    ``needs_state``.  Raises :class:`InterfaceError` naming the variable."""
    required = dict(VEHICLE_INTERFACE)
    required.update({f"w[{i}]": ("output", "m") for i in range(1, (n_dofs or 0) + 1)})
    _check_interface(model_description, "vehicle", required, needs_state, parameters)


class FMUSubsystem:
    """One FMU instance behind the :class:`~wheelrail.subsystem.Subsystem` interface."""

    def __init__(
        self,
        path: str | Path,
        input_name: str,
        parameters: Mapping[str, Any],
        instance_name: str | None = None,
        stop_time: float | None = None,
    ) -> None:
        self.path = Path(path)
        md = read_model_description(str(self.path))
        self.name = instance_name or md.coSimulation.modelIdentifier
        self.input_name = input_name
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
        self._in_vr = (fmi2ValueReference * 1)(self._vr(input_name))
        self._in_val = (fmi2Real * 1)()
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
    def set_input(self, value: float) -> None:
        self._in_val[0] = value
        if self._set_real(self._c, self._in_vr, 1, self._in_val) > 1:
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


# -- parameters from a scenario ---------------------------------------------------------
def track_parameters(s: Scenario, input_mode: InputMode) -> dict[str, Any]:
    params: dict[str, Any] = {
        "E": s.E, "I": s.I, "rho": s.rho, "K0": s.K0, "c": s.c, "G_P": s.G_P, "H_P": s.H_P,
        "v": s.v, "track_model": s.track_model, "hold": s.track_hold, "input_mode": input_mode.value,
        "e": s.e if s.irregularity == "corrugation" else 0.0,
        "x_z1": s.x_z1, "x_z2": s.x_z2, "wavelength": s.wavelength,
        "profile_file": str(Path(s.profile_file).resolve()) if s.irregularity == "profile" else "",
    }
    if s.initial == "static":
        params["initial"] = "static"
    return params


def vehicle_parameters(s: Scenario, input_mode: InputMode) -> dict[str, Any]:
    """The Vehicle FMU's parameters; for a vehicle file only the contact, `initial` and
    input_mode (the file's matrices, loads and g are built into the FMU)."""
    params: dict[str, Any] = {
        "C_H": s.C_H, "k_c": s.k_c, "contact": s.contact, "initial": s.initial, "input_mode": input_mode.value,
    }
    if s.vehicle_file:
        return params
    params.update({"gravity": s.gravity, "g": s.g})
    for i, m in enumerate(s.m, start=1):
        params[f"m[{i}]"] = m
    for i, (k, c) in enumerate(zip(s.k, s.c_vehicle), start=1):
        params[f"k[{i}]"] = k
        params[f"c[{i}]"] = c
    return params


def _source_digest() -> str:
    """Hash of the sources an FMU carries, so cached builds follow code changes."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in ("track_model", "vehicle_model", "cosim_component", "fmu_src"):
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def default_fmu_cache() -> Path:
    base = os.environ.get("WHEELRAIL_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "wheelrail"
    )
    return Path(base) / "fmus"


def ensure_fmus(
    n_masses: int, fmu_dir: str | Path | None = None, vehicle_file: str | Path | None = None
) -> tuple[Path, Path]:
    """Paths of Track.fmu and Vehicle.fmu for N masses, or for the general vehicle of
    ``vehicle_file``: taken from ``fmu_dir`` if it holds them, else built into a
    content-addressed cache (atomically, safe for parallel runs)."""
    spec = None
    if vehicle_file:
        from .vehicle_file import load_vehicle_toml

        spec = load_vehicle_toml(vehicle_file).to_config()
    if fmu_dir is not None:
        d = Path(fmu_dir)
        track, vehicle = d / "Track.fmu", d / "Vehicle.fmu"
        if track.is_file() and vehicle.is_file():
            return track, vehicle
    else:
        kind = f"N{n_masses}" if spec is None else "V" + hashlib.sha256(
            json.dumps(spec, sort_keys=True).encode()).hexdigest()[:12]
        d = default_fmu_cache() / f"{_source_digest()}-{kind}"
        track, vehicle = d / "Track.fmu", d / "Vehicle.fmu"
        if track.is_file() and vehicle.is_file():
            return track, vehicle
    from fmu_src.build import build_fmus

    d.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=d.parent))
    try:
        build_fmus(tmp, n_masses=n_masses, vehicle=spec)
        d.mkdir(parents=True, exist_ok=True)
        for name in ("Track.fmu", "Vehicle.fmu"):
            os.replace(tmp / name, d / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return track, vehicle


def fmu_subsystems(
    scenario: Scenario, input_mode: InputMode, fmu_dir: str | Path | None = None
) -> tuple[FMUSubsystem, FMUSubsystem]:
    """Check the interfaces, then instantiate and parameterise both FMUs for ``scenario``
    (in initialisation mode)."""
    track_path, vehicle_path = ensure_fmus(scenario.n_masses, fmu_dir, scenario.vehicle_file or None)
    needs_state = input_mode is InputMode.STEP_END  # the step iteration rolls back
    track_params, vehicle_params = track_parameters(scenario, input_mode), vehicle_parameters(scenario, input_mode)
    check_track_interface(read_model_description(str(track_path)), needs_state, track_params)
    check_vehicle_interface(
        read_model_description(str(vehicle_path)), scenario.n_masses, needs_state, vehicle_params
    )
    track = FMUSubsystem(track_path, "P", track_params, "Track", scenario.tend)
    try:
        vehicle = FMUSubsystem(vehicle_path, "u_rail", vehicle_params, "Vehicle", scenario.tend)
    except Exception:
        track.terminate()
        raise
    return track, vehicle
