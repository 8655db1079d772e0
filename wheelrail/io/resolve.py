"""What a user names as a scenario: a built-in, a TOML file or an SSP archive."""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError
from ..model.scenario import Scenario
from .scenario_files import builtin, builtin_names, load_toml


def load_scenario(spec: str | Path) -> Scenario:
    """A built-in name, a path to a TOML scenario file, or an SSP (.ssp archive, .ssd file
    or unpacked folder holding wheelrail's Track and Vehicle FMUs)."""
    text = str(spec)
    if text in builtin_names():
        return builtin(text)
    path = Path(text)
    if text.endswith((".ssp", ".ssd")) or (path.is_dir() and (path / "SystemStructure.ssd").is_file()):
        from .ssp import load_ssp

        return load_ssp(path)
    if path.is_dir():
        raise ScenarioError(f"scenario {text!r} is a folder, neither a TOML file nor an SSP")
    if text.endswith(".toml") or path.exists():
        return load_toml(path)
    raise ScenarioError(
        f"unknown scenario {text!r}; built-ins: {', '.join(builtin_names())}, or a .toml or .ssp file"
    )
