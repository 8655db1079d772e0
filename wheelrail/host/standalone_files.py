"""Where the standalone (C) FMUs of a run come from: built for the scenario in its FMI version
(key ``fmi``) by :mod:`fmu_src.standalone_build`, or a folder the user names, their build records
checked (:func:`~wheelrail.host.interface.check_build`).  Python FMUs come from
:mod:`wheelrail.host.cache`; the standalone ones are built per run, into a temporary folder."""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Callable

from fmu_src.standalone_build import build_standalone_track

from ..errors import ScenarioError
from ..model.build_record import BuildRecord
from ..model.choices import FmuKind
from ..model.scenario import Scenario
from .fmi_instance import ExtractedFMU
from .interface import check_build


def build_standalone(build: Callable[..., object], scenario: Scenario, dest: Path) -> object:
    """``build(scenario, dest)`` (a builder of :mod:`fmu_src.standalone_build`) in the scenario's
    FMI version (key ``fmi``)."""
    return build(scenario, dest, fmi_version=scenario.run.fmi.value)


def standalone_track(scenario: Scenario, fmu_dir: str | Path | None) -> ExtractedFMU:
    """The standalone Track.fmu alone (for another tool's vehicle FMU), extracted: ``fmu_dir``'s,
    or built for ``scenario`` in its FMI version into a temporary folder; its build record
    checked (standalone, FMI version, contacts)."""
    wanted = BuildRecord("Track", contacts=scenario.n_contacts, kind=FmuKind.STANDALONE.value,
                         fmi=scenario.run.fmi.standard)
    if fmu_dir is not None:
        path = Path(fmu_dir, "Track.fmu")
        if not path.is_file():
            raise ScenarioError(f"--fmu-dir {str(fmu_dir)!r} holds no Track.fmu")
        check_build(path, wanted)
        return ExtractedFMU.open(path)
    with tempfile.TemporaryDirectory(prefix="wheelrail_standalone_track_") as folder:
        path = Path(folder, "Track.fmu")
        build_standalone(build_standalone_track, scenario, path)
        check_build(path, wanted)
        return ExtractedFMU.open(path)  # its own extracted copy: the temporary folder may go
