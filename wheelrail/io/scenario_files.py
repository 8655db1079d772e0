"""Scenario files, the built-ins, and the files a scenario's keys name: the reading of them all.

A scenario is a TOML file of flat keys; the built-ins are TOML files in
``wheelrail/model/scenarios``.  ``scenario = "NAME"`` in a file (or a dict) starts from that
built-in.  File keys (``vehicle_file``, ``profile_file``, ``vehicle_fmu``, ``track_file``) given
as relative paths are relative to the scenario file that names them; ``vehicle_file`` and
``track_file`` may also be the bare name of a shipped vehicle or track.

The model layer opens no file (:mod:`wheelrail.model.scenario_inputs`): :func:`read_inputs`
reads what the keys name (the vehicle TOML, the profile CSV, the track TOML; the vehicle FMU
is checked to exist), the model's parsers check it, and :func:`from_keys` hands it to
:func:`wheelrail.model.scenario.build`.  :func:`replaced` is ``Scenario.replace`` that reads
the files of changed file keys.  Errors are one-line ScenarioErrors naming the key.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from track_model.irregularity import ProfileIrregularity

from ..errors import ScenarioError
from ..files import read_text, read_toml, resolve_relative, shipped_names, shipped_or_given
from .. import model
from ..model import profile_file
from ..model.scenario import Scenario, build, check_keys
from ..model.scenario_inputs import FILE_KEYS, TRACKS_DIR, Inputs, files_to_read, track_file_values
from ..model.vehicle_file import VEHICLES_DIR, VehicleSpec, spec_from_file

#: The built-in scenarios (data of the model layer, read here).
SCENARIO_DIR = Path(model.__file__).parent / "scenarios"


# -- the files a scenario's keys name ----------------------------------------------------
def vehicle_path(path: str | Path) -> Path:
    """The vehicle file ``path``: a file, or the bare name of a shipped one (wheelrail/model/vehicles)."""
    p = shipped_or_given(path, VEHICLES_DIR)
    if p.is_file():
        return p
    if p.is_dir():
        raise ScenarioError(f"vehicle file {str(path)!r} is a folder, not a file", key="vehicle_file")
    raise ScenarioError(f"vehicle file {str(path)!r} does not exist (shipped: {shipped_names(VEHICLES_DIR)})",
                        key="vehicle_file")


def load_vehicle_toml(path: str | Path) -> VehicleSpec:
    """Read and validate a vehicle file; ScenarioError "vehicle file NAME: ..." naming the key."""
    p = vehicle_path(path)
    return spec_from_file(read_toml(p, "vehicle file", key="vehicle_file"), p)


def read_profile_csv(path: str | Path) -> ProfileIrregularity:
    """The profile in CSV file ``path``; ScenarioError naming the file, the line and the key."""
    return profile_file.parse_profile_csv(read_text(path, profile_file.WHAT, profile_file.KEY), path)


def read_track_file(path: str) -> dict[str, Any]:
    """The scenario keys of track file ``path`` (a file, or the bare name of a shipped one in
    wheelrail/model/tracks); one-line ScenarioError naming the file and the key otherwise."""
    p = shipped_or_given(path, TRACKS_DIR)
    if not p.is_file() and not p.is_dir():
        raise ScenarioError(f"scenario key `track_file`: track file {path!r} does not exist "
                            f"(shipped: {shipped_names(TRACKS_DIR)})", key="track_file")
    return track_file_values(read_toml(p, "track file", key="track_file"), p)


def check_vehicle_fmu(path: str) -> None:
    """``path`` names an existing .fmu file (ScenarioError naming `vehicle_fmu` otherwise)."""
    if not path.endswith(".fmu") or not Path(path).is_file():
        raise ScenarioError(f"scenario key `vehicle_fmu` must name an existing .fmu file, got {path!r}",
                            key="vehicle_fmu")


def read_inputs(data: Mapping[str, Any]) -> Inputs:
    """Read the files the flat scenario keys ``data`` name (module docstring)."""
    files = files_to_read(data)
    spec = load_vehicle_toml(files["vehicle_file"]) if "vehicle_file" in files else None
    if "vehicle_fmu" in files:
        check_vehicle_fmu(files["vehicle_fmu"])
    profile = read_profile_csv(files["profile_file"]) if "profile_file" in files else None
    track = read_track_file(files["track_file"]) if "track_file" in files else None
    return Inputs(spec, profile, track, files)


def from_keys(data: Mapping[str, Any]) -> Scenario:
    """A scenario from its flat keys, the files they name read (:func:`read_inputs`)."""
    check_keys(data)  # an unknown key first, as before any file is read
    return build(data, read_inputs(data))


def replaced(scenario: Scenario, **changes: Any) -> Scenario:
    """``scenario.replace(**changes)``, the files of the new keys read (a changed file key too)."""
    return scenario.replace(read_inputs({**scenario.to_dict(), **changes}), **changes)


# -- scenario files and the built-ins ----------------------------------------------------
def from_dict(data: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> Scenario:
    """A scenario from a flat mapping; a ``scenario = NAME`` built-in first, then ``base``."""
    data = dict(data)
    merged: dict[str, Any] = {}
    parent = data.pop("scenario", None)
    if parent is not None:
        merged.update(builtin(str(parent)).to_dict())
    if base:
        merged.update(base)
    merged.update(data)
    return from_keys(merged)


def _relative_files(data: dict[str, Any], folder: Path) -> None:
    """Resolve the file keys of a file's table against its folder (see module docstring)."""
    for key in FILE_KEYS:
        value = data.get(key)
        if not isinstance(value, str) or not value:
            continue
        if key == "vehicle_file" and not (folder / value).exists() and (VEHICLES_DIR / value).is_file():
            continue  # the bare name of a shipped vehicle
        if key == "track_file" and not (folder / value).exists() and (TRACKS_DIR / value).is_file():
            continue  # the bare name of a shipped track
        data[key] = resolve_relative(value, folder)


def load_toml(path: str | Path) -> Scenario:
    """Read a scenario TOML file (flat keys; ``scenario = "NAME"`` starts from a built-in)."""
    p = Path(path)
    data = read_toml(p, "scenario file")
    data.setdefault("name", p.stem)
    _relative_files(data, p.parent.resolve())
    try:
        return from_dict(data)
    except ScenarioError as exc:
        raise ScenarioError(f"scenario file {p.name}: {exc}", key=exc.key) from None


def builtin_names() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def builtin(name: str) -> Scenario:
    """A built-in scenario by name."""
    path = SCENARIO_DIR / f"{name}.toml"
    if not path.is_file():
        raise ScenarioError(f"unknown scenario {name!r}; built-ins: {', '.join(builtin_names())}")
    return load_toml(path)
