"""The files an FMU's parameters name, read by the FMU itself at run time.

The host side reads the files a scenario names in the I/O layer
(:func:`wheelrail.io.scenario_files.read_inputs`), which sits above the FMUs and is not shipped
in them; the model layer opens no file.  So a slave whose parameters name a file opens it here
and hands what it holds to :func:`wheelrail.model.scenario.build` as
:class:`~wheelrail.model.scenario_inputs.Inputs`: Track.fmu's ``profile_file`` (a CSV, when
irregularity = "profile") and ``track_file`` (a track TOML, or the bare name of a track shipped
in the FMU), and WheelRail.fmu's vehicle file, shipped in its resources (a bare name: a vehicle
shipped in the FMU).  The same readers
(:mod:`wheelrail.files`) and parsers (the model's) as the host side's; a vehicle FMU is no FMU
parameter (WheelRail.fmu refuses one).
"""
from __future__ import annotations

from typing import Any, Mapping

from wheelrail.files import read_text, read_toml, shipped_or_given
from wheelrail.model import profile_file
from wheelrail.model.scenario_inputs import TRACKS_DIR, Inputs, files_to_read, track_file_values
from wheelrail.model.vehicle_file import VEHICLES_DIR, spec_from_file


def read_parameter_files(keys: Mapping[str, Any]) -> Inputs:
    """What the files the scenario keys ``keys`` name hold (one-line ScenarioErrors naming the key)."""
    files = files_to_read(keys)
    spec = profile = track = None
    if "vehicle_file" in files:
        path = shipped_or_given(files["vehicle_file"], VEHICLES_DIR)
        spec = spec_from_file(read_toml(path, "vehicle file", key="vehicle_file"), path)
    if "profile_file" in files:
        path = files["profile_file"]
        profile = profile_file.parse_profile_csv(read_text(path, profile_file.WHAT, profile_file.KEY), path)
    if "track_file" in files:
        path = shipped_or_given(files["track_file"], TRACKS_DIR)
        track = track_file_values(read_toml(path, "track file", key="track_file"), path)
    return Inputs(spec, profile, track, {key: files[key] for key in files if key != "vehicle_fmu"})
