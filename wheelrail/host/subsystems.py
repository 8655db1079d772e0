"""An FMU's subsystem for the FMU backend, by its FMI version (one place that picks)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from .fmi_instance import ExtractedFMU, FMIInstance
from .fmpy3_subsystem import FMU3Subsystem
from .fmpy_subsystem import FMUSubsystem


def open_subsystem(
    fmu: ExtractedFMU | str | Path,
    input_names: Sequence[str],
    parameters: Mapping[str, Any],
    instance_name: str | None = None,
    stop_time: float | None = None,
) -> FMIInstance:
    """The subsystem for ``fmu`` by its modelDescription's fmiVersion: an FMI 2.0
    :class:`~wheelrail.host.fmpy_subsystem.FMUSubsystem` or an FMI 3.0
    :class:`~wheelrail.host.fmpy3_subsystem.FMU3Subsystem` (same arguments, same interface)."""
    files = fmu if isinstance(fmu, ExtractedFMU) else ExtractedFMU.open(fmu)
    cls = FMU3Subsystem if files.fmi3 else FMUSubsystem
    return cls(files, input_names, parameters, instance_name, stop_time)
