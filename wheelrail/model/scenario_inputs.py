"""What the files a scenario's keys name hold, handed to :func:`wheelrail.model.scenario.build`.

The model layer opens no file.  Whoever builds a scenario from keys that name files reads them
first and hands in what they hold as :class:`Inputs`:

* ``vehicle_file``: the vehicle TOML's spec (parsed by
  :func:`~wheelrail.model.vehicle_file.spec_from_file`), held as ``scenario.vehicle.spec``;
* ``profile_file`` with irregularity = "profile": the CSV's samples (parsed by
  :func:`~wheelrail.model.profile_file.parse_profile_csv`), held as ``scenario.irregularity.profile``;
* ``track_file``: the discrete track's scenario keys of a track TOML (checked by
  :func:`track_file_values`; shipped ones in wheelrail/model/tracks, found by bare name), held as
  ``scenario.track.file_values``; the scenario's own keys win over the file's;
* ``vehicle_fmu``: that it names an existing .fmu file (what the FMU declares is checked by
  :mod:`wheelrail.host.interface` before a run).

The reading is :func:`wheelrail.io.scenario_files.read_inputs` (the host side: every scenario
a user names goes through it); the FMU slaves read the files their parameters name at run time
themselves (:func:`fmu_src.parameter_files.read_parameter_files`; they sit below the I/O layer).
:attr:`Inputs.read` says for which value of each file key the contents were read, so that a
scenario built from other values refuses them (:func:`check_inputs`): a one-line ScenarioError
naming the key.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from track_model.irregularity import ProfileIrregularity

from ..errors import ScenarioError
from .choices import IrregularityKind
from .vehicle_file import VehicleSpec

#: Scenario keys that name files, in the order they are read.
FILE_KEYS = ("vehicle_file", "profile_file", "vehicle_fmu", "track_file")


@dataclass(frozen=True)
class Inputs:
    """What the file keys of a scenario name: the vehicle file's spec, the profile's samples,
    the track file's keys; ``read`` maps each file key read to the value it had (its path as
    the scenario names it; a vehicle FMU's only checked to exist)."""

    spec: VehicleSpec | None = None
    profile: ProfileIrregularity | None = None
    track: dict[str, Any] | None = None  # the keys of `track_file`
    read: Mapping[str, str] = field(default_factory=dict)


#: Shipped track files, found by bare file name when no such file exists.
TRACKS_DIR = Path(__file__).parent / "tracks"
#: What a track file holds besides its name and description: the discrete track's keys.
TRACK_FILE_KEYS = ("rail_beam", "rail_E", "rail_G", "rail_kappa", "rail_A", "rail_I", "rail_density", "rail_beta",
                   "sleeper_spacing", "pad_k", "pad_c", "sleeper_mass", "ballast_k", "ballast_c")


def track_file_values(data: Mapping[str, Any], path: str | Path) -> dict[str, Any]:
    """The scenario keys of the table ``data`` of track file ``path``: :data:`TRACK_FILE_KEYS`
    only (plus ``name``, ``description``); one-line ScenarioError naming the file and the key
    otherwise.  Values are checked by the track section."""
    unknown = [k for k in data if k not in ("name", "description", *TRACK_FILE_KEYS)]
    if unknown:
        raise ScenarioError(f"track file {Path(path).name}: unknown key `{unknown[0]}`; allowed keys: name, "
                            f"description, {', '.join(TRACK_FILE_KEYS)}", key="track_file")
    return {k: v for k, v in data.items() if k in TRACK_FILE_KEYS}


def _path(data: Mapping[str, Any], key: str) -> str:
    value = data.get(key, "")
    return value if isinstance(value, str) else ""  # a wrong type: the section's check names the key


def files_to_read(data: Mapping[str, Any]) -> dict[str, str]:
    """The file keys of the flat scenario keys ``data`` whose files a scenario needs, with
    their paths: every set file key, ``profile_file`` only with irregularity = "profile"."""
    profiled = data.get("irregularity") in (IrregularityKind.PROFILE, IrregularityKind.PROFILE.value)
    return {key: path for key in FILE_KEYS if (path := _path(data, key)) and (key != "profile_file" or profiled)}


def check_inputs(data: Mapping[str, Any], inputs: Inputs) -> Inputs:
    """The ``inputs`` of the files ``data`` needs, those of keys it no longer sets dropped;
    ScenarioError naming the first file key whose file ``inputs`` was not read for."""
    needed = files_to_read(data)
    for key, path in needed.items():
        if inputs.read.get(key) != path:
            raise ScenarioError(
                f"scenario key `{key}`: the file {path!r} was not read (the model layer opens no file: change a "
                "file key with wheelrail.replaced, build from keys with wheelrail.io.scenario_files.from_keys, "
                "or hand in what the file holds as inputs)", key=key)
    return Inputs(inputs.spec if "vehicle_file" in needed else None,
                  inputs.profile if "profile_file" in needed else None,
                  inputs.track if "track_file" in needed else None, {k: inputs.read[k] for k in needed})
