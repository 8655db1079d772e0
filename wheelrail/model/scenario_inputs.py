"""The files a scenario's keys name, read once, where a scenario is built from its keys.

:func:`wheelrail.model.scenario.build` calls :func:`read_inputs` before it constructs the
sections, which hold what was read and never open a file themselves:

* ``vehicle_file``: the vehicle TOML (:func:`~wheelrail.model.vehicle_file.load_vehicle_toml`),
  held as ``scenario.vehicle.spec``;
* ``profile_file`` with irregularity = "profile": the CSV's samples
  (:func:`~wheelrail.model.profile_file.read_profile_csv`), held as ``scenario.irregularity.profile``;
* ``track_file``: a track TOML of the discrete track's scenario keys (:func:`read_track_file`;
  shipped ones in wheelrail/model/tracks, found by bare name), held as ``scenario.track.file_values``;
  the scenario's own keys win over the file's;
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
from .files import read_toml
from .profile_file import read_profile_csv
from .vehicle_file import VehicleSpec, load_vehicle_toml


@dataclass(frozen=True)
class Inputs:
    """What the file keys of a scenario name: the vehicle file's spec and the profile's samples."""

    spec: VehicleSpec | None = None
    profile: ProfileIrregularity | None = None
    track: dict[str, Any] | None = None  # the keys of `track_file`


#: Shipped track files, found by bare file name when no such file exists.
TRACKS_DIR = Path(__file__).parent / "tracks"
#: What a track file holds besides its name and description: the discrete track's keys.
TRACK_FILE_KEYS = ("rail_beam", "rail_E", "rail_G", "rail_kappa", "rail_A", "rail_I", "rail_density", "rail_beta",
                   "sleeper_spacing", "pad_k", "pad_c", "sleeper_mass", "ballast_k", "ballast_c")


def read_track_file(path: str) -> dict[str, Any]:
    """The scenario keys of track file ``path`` (a file, or the bare name of a shipped one):
    :data:`TRACK_FILE_KEYS` only (plus ``name``, ``description``); one-line ScenarioError naming
    the file and the key otherwise.  Values are checked by the track section."""
    p = Path(path)
    shipped = TRACKS_DIR / p.name
    if not p.is_file() and p.parent == Path(".") and shipped.is_file():
        p = shipped
    if not p.is_file() and not p.is_dir():
        names = ", ".join(sorted(q.name for q in TRACKS_DIR.glob("*.toml")))
        raise ScenarioError(f"scenario key `track_file`: track file {path!r} does not exist (shipped: {names})",
                            key="track_file")
    data = read_toml(p, "track file", key="track_file")
    unknown = [k for k in data if k not in ("name", "description", *TRACK_FILE_KEYS)]
    if unknown:
        raise ScenarioError(f"track file {p.name}: unknown key `{unknown[0]}`; allowed keys: name, description, "
                            f"{', '.join(TRACK_FILE_KEYS)}", key="track_file")
    return {k: v for k, v in data.items() if k in TRACK_FILE_KEYS}


def _path(data: Mapping[str, Any], key: str) -> str:
    value = data.get(key, "")
    return value if isinstance(value, str) else ""


def read_inputs(data: Mapping[str, Any]) -> Inputs:
    """Read the files the flat scenario keys ``data`` name (module docstring)."""
    vehicle_file, profile_file, vehicle_fmu, track_file = (
        _path(data, key) for key in ("vehicle_file", "profile_file", "vehicle_fmu", "track_file"))
    spec = load_vehicle_toml(vehicle_file) if vehicle_file else None
    if vehicle_fmu and (not vehicle_fmu.endswith(".fmu") or not Path(vehicle_fmu).is_file()):
        raise ScenarioError(f"scenario key `vehicle_fmu` must name an existing .fmu file, got {vehicle_fmu!r}",
                            key="vehicle_fmu")
    profiled = data.get("irregularity") in (IrregularityKind.PROFILE, IrregularityKind.PROFILE.value)
    profile = read_profile_csv(profile_file) if profiled and profile_file else None
    return Inputs(spec, profile, read_track_file(track_file) if track_file else None)
