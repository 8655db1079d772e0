"""Shared fixtures: FMUs built once per session, and instances driven through fmpy.

* ``fmu_build(n_masses=3)`` -> :class:`BuiltFmus` (Track.fmu, Vehicle.fmu), built once per N
  per session into a temporary folder.
* ``fmu_dir`` -> the folder holding the N = 3 build.
* ``open_fmu(path, name=None, values=None)`` -> :class:`FmuInstance`: instantiated through
  fmpy's FMU2Slave with a logger, in initialisation mode, with ``values`` set; freed at
  teardown.  Each FMU is extracted once per session.

Every session has its own ``$WHEELRAIL_CACHE`` (FMUs and fits) in its temporary folder, so
no test reads or writes ``~/.cache``; subprocesses inherit it through the environment.  The
hypothesis profile is ``ci`` (derandomized) in CI and ``dev`` (random) elsewhere: tests/seeds.py.
"""
from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

import pytest
from hypothesis import settings as hypothesis_settings

from seeds import FMI_FUZZ_SEED, IN_CI

hypothesis_settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
hypothesis_settings.register_profile("dev", print_blob=True)
hypothesis_settings.load_profile("ci" if IN_CI else "dev")


def pytest_report_header(config) -> str:  # noqa: ANN001
    where = "CI: fixed seeds" if IN_CI else "random seeds (CI=true fixes them)"
    return f"wheelrail: {where}; FMI call fuzz seed {FMI_FUZZ_SEED} (WHEELRAIL_FMI_FUZZ_SEED replays one)"


@pytest.fixture(scope="session", autouse=True)
def _session_cache(tmp_path_factory) -> Iterator[Path]:
    """$WHEELRAIL_CACHE: a folder of this session's own, set before any other fixture runs."""
    folder = tmp_path_factory.mktemp("wheelrail-cache")
    before = os.environ.get("WHEELRAIL_CACHE")
    os.environ["WHEELRAIL_CACHE"] = str(folder)
    yield folder
    if before is None:
        os.environ.pop("WHEELRAIL_CACHE", None)
    else:
        os.environ["WHEELRAIL_CACHE"] = before

#: fmi2Status codes as fmpy reports them.
FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)


@dataclass(frozen=True)
class BuiltFmus:
    track: Path
    vehicle: Path
    n_masses: int

    @property
    def folder(self) -> Path:
        return self.track.parent


@pytest.fixture(scope="session")
def fmu_build(tmp_path_factory) -> Callable[[int], BuiltFmus]:
    """Factory: the FMUs for a vehicle of ``n_masses`` masses, built once per N."""
    from fmu_src.build import build_fmus

    cache: dict[int, BuiltFmus] = {}

    def build(n_masses: int = 3) -> BuiltFmus:
        if n_masses not in cache:
            folder = tmp_path_factory.mktemp(f"fmus_n{n_masses}")
            track, vehicle = build_fmus(folder, n_masses)
            cache[n_masses] = BuiltFmus(track, vehicle, n_masses)
        return cache[n_masses]

    return build


@pytest.fixture(scope="session")
def fmu_dir(fmu_build) -> Path:
    """Folder with Track.fmu and Vehicle.fmu (N = 3)."""
    return fmu_build(3).folder


class FmuInstance:
    """One FMU instance through fmpy's FMU2Slave, with its log messages collected."""

    def __init__(self, path: Path, unzip_dir: str, name: str) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        md = read_model_description(str(path))
        self.name = name
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)

        def logger(env, instance, status, category, message) -> None:
            self.messages.append((status, (category or b"").decode(), (message or b"").decode()))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzip_dir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        # loggingOn=True: pythonfmu 0.7 drops every log message, errors included, without it
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        self._freed = False
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()

    def vr(self, names: Sequence[str]) -> list[int]:
        return [self.variables[n].valueReference for n in names]

    def set(self, values: Mapping[str, float | str]) -> None:
        reals = {k: v for k, v in values.items() if self.variables[k].type == "Real"}
        strings = {k: v for k, v in values.items() if self.variables[k].type == "String"}
        integers = {k: v for k, v in values.items() if self.variables[k].type == "Integer"}
        booleans = {k: v for k, v in values.items() if self.variables[k].type == "Boolean"}
        assert len(reals) + len(strings) + len(integers) + len(booleans) == len(values), values  # none dropped
        if reals:
            self.fmu.setReal(self.vr(list(reals)), [float(v) for v in reals.values()])
        if integers:
            self.fmu.setInteger(self.vr(list(integers)), [int(v) for v in integers.values()])
        if booleans:
            self.fmu.setBoolean(self.vr(list(booleans)), [bool(v) for v in booleans.values()])
        if strings:
            self.fmu.setString(self.vr(list(strings)), list(strings.values()))

    def get(self, names: Sequence[str]) -> list[float]:
        return self.fmu.getReal(self.vr(names))

    def get_string(self, name: str) -> str:
        return self.fmu.getString(self.vr([name]))[0].decode()

    def init(self) -> None:
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def errors(self) -> list[str]:
        return [m for status, _, m in self.messages if status == FMI2_ERROR]

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            self.fmu.freeInstance()


@pytest.fixture(scope="session")
def _unzipped(tmp_path_factory) -> Callable[[Path], str]:
    from fmpy import extract

    cache: dict[Path, str] = {}

    def unzip(path: Path) -> str:
        path = Path(path).resolve()
        if path not in cache:
            cache[path] = extract(str(path), unzipdir=str(tmp_path_factory.mktemp(path.stem)))
        return cache[path]

    return unzip


_names = itertools.count()


@pytest.fixture
def open_fmu(_unzipped) -> Iterator[Callable[..., FmuInstance]]:
    """Factory: an instance of the FMU at ``path`` in initialisation mode with ``values`` set."""
    opened: list[FmuInstance] = []

    def open_(path: Path, name: str | None = None, values: Mapping[str, float | str] | None = None) -> FmuInstance:
        inst = FmuInstance(Path(path), _unzipped(path), name or f"{Path(path).stem}{next(_names)}")
        opened.append(inst)
        if values:
            inst.set(values)
        return inst

    yield open_
    for inst in reversed(opened):
        inst.free()


#: The shipped general-vehicle example (docs/vehicles.md).
RESILIENT_WHEEL_TOML = (
    Path(__file__).resolve().parents[1] / "wheelrail" / "model" / "vehicles" / "resilient_wheel_vehicle.toml"
)


@pytest.fixture(scope="session")
def vehicle_toml_fmu(tmp_path_factory) -> Path:
    """Vehicle.fmu of the resilient-wheel example vehicle file, built once per session."""
    from fmu_src.build import build_vehicle_fmu
    from wheelrail.io.scenario_files import load_vehicle_toml

    folder = tmp_path_factory.mktemp("fmu_vehicle_toml")
    return build_vehicle_fmu(load_vehicle_toml(RESILIENT_WHEEL_TOML), folder / "Vehicle.fmu")


@pytest.fixture(scope="session")
def coupled_fmu(tmp_path_factory) -> Path:
    """WheelRail.fmu (the coupled-system FMU) of paper-fig8c, built once per session."""
    from fmu_src.build import build_coupled_fmu
    from wheelrail.io.scenario_files import builtin

    return build_coupled_fmu(builtin("paper-fig8c"), tmp_path_factory.mktemp("fmu_coupled"))
