"""The files a scenario's keys name, read once, where a scenario is built from its keys.

:func:`wheelrail.model.scenario.build` calls :func:`read_inputs` before it constructs the
sections, which hold what was read and never open a file themselves:

* ``vehicle_file``: the vehicle TOML (:func:`~wheelrail.model.vehicle_file.load_vehicle_toml`),
  held as ``scenario.vehicle.spec``;
* ``profile_file`` with irregularity = "profile": the CSV's samples
  (:func:`~wheelrail.model.profile_file.read_profile_csv`), held as ``scenario.irregularity.profile``;
* ``vehicle_fmu``: it must name an existing .fmu file (what the FMU declares is checked by
  :mod:`wheelrail.host.interface` before a run).

It lives in the model layer, not in wheelrail.io, because the FMUs' slaves (fmu_src, below
the I/O layer) build scenarios from keys that name files: Track.fmu's ``profile_file``
parameter, the vehicle file shipped in WheelRail.fmu.  A value of the wrong type is left to
the section's check (a ScenarioError naming the key); errors are the readers' one-line
ScenarioErrors naming the key.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from track_model.irregularity import ProfileIrregularity

from ..errors import ScenarioError
from .choices import IrregularityKind
from .profile_file import read_profile_csv
from .vehicle_file import VehicleSpec, load_vehicle_toml


@dataclass(frozen=True)
class Inputs:
    """What the file keys of a scenario name: the vehicle file's spec and the profile's samples."""

    spec: VehicleSpec | None = None
    profile: ProfileIrregularity | None = None


def _path(data: Mapping[str, Any], key: str) -> str:
    value = data.get(key, "")
    return value if isinstance(value, str) else ""


def read_inputs(data: Mapping[str, Any]) -> Inputs:
    """Read the files the flat scenario keys ``data`` name (module docstring)."""
    vehicle_file, profile_file, vehicle_fmu = (_path(data, key) for key in ("vehicle_file", "profile_file",
                                                                             "vehicle_fmu"))
    spec = load_vehicle_toml(vehicle_file) if vehicle_file else None
    if vehicle_fmu and (not vehicle_fmu.endswith(".fmu") or not Path(vehicle_fmu).is_file()):
        raise ScenarioError(f"scenario key `vehicle_fmu` must name an existing .fmu file, got {vehicle_fmu!r}",
                            key="vehicle_fmu")
    profiled = data.get("irregularity") in (IrregularityKind.PROFILE, IrregularityKind.PROFILE.value)
    profile = read_profile_csv(profile_file) if profiled and profile_file else None
    return Inputs(spec, profile)
