"""The three standalone FMUs of a built-in, for the tests that run them side by side.

* :func:`standalone_trio` ``(name, folder, fmi="2")`` -> {"Track": path, "Vehicle": path,
  "WheelRail": path}: Track.fmu and Vehicle.fmu (fmu_src.standalone_build) and WheelRail.fmu
  (fmu_src.standalone_coupled) of built-in ``name``, FMI 2.0 or 3.0, written into ``folder``.
"""
from __future__ import annotations

from pathlib import Path

from fmu_src.standalone_build import build_standalone_fmus
from fmu_src.standalone_coupled import build_standalone_wheelrail
from wheelrail.io.scenario_files import builtin


def standalone_trio(name: str, folder: Path, fmi: object = "2") -> dict[str, Path]:
    """Track.fmu, Vehicle.fmu and WheelRail.fmu of built-in ``name`` in ``folder`` (module docstring)."""
    scenario = builtin(name)
    track, vehicle = build_standalone_fmus(scenario, folder, fmi)
    return {"Track": track, "Vehicle": vehicle,
            "WheelRail": build_standalone_wheelrail(scenario, Path(folder) / "WheelRail.fmu", fmi)}
