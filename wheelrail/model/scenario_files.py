"""Scenario files and the built-ins: TOML files of flat scenario keys.

``scenario = "NAME"`` in a file (or a dict) starts from that built-in.  File keys
(``vehicle_file``, ``profile_file``, ``vehicle_fmu``, ``track_file``) given as relative paths are relative to
the scenario file that names them; ``vehicle_file`` and ``track_file`` may also be the bare name of a
shipped vehicle or track.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ..errors import ScenarioError
from .files import read_toml, resolve_relative
from .scenario import Scenario, build
from .scenario_inputs import TRACKS_DIR
from .vehicle_file import VEHICLES_DIR

SCENARIO_DIR = Path(__file__).parent / "scenarios"
#: Scenario keys that name files.
FILE_KEYS = ("vehicle_file", "profile_file", "vehicle_fmu", "track_file")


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
    return build(merged)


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
