"""The standalone (C) Track.fmu and Vehicle.fmu as subsystems of wheelrail's master.

:func:`standalone_subsystems` builds the pair for a scenario (:mod:`fmu_src.standalone_build`)
or takes a built one, checks both FMUs' interfaces as for the Python FMUs
(:mod:`wheelrail.host.interface`: their build records, standalone, of the scenario's FMI version
(key ``fmi``) and for its vehicle and contacts, and their variables) and instantiates them
through fmpy (FMI 2.0 or 3.0, :func:`~wheelrail.host.fmi_instance.open_subsystem`) with the
scenario's parameters; the run
is :func:`wheelrail.run.scenario.run_scenario` with ``fmus="standalone"``.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from fmu_src.standalone_build import build_standalone_fmus, check_supported

from ..errors import ScenarioError
from ..model.assemble import input_mode_for
from ..model.build_record import BuildRecord
from ..model.choices import FmuKind
from ..model.scenario import Scenario
from .fmi_instance import FMIInstance
from .interface import check_build
from .run import open_pair
from .standalone_files import build_standalone


def standalone_pair(scenario: Scenario, fmu_dir: str | Path, build: bool) -> tuple[Path, Path]:
    """Track.fmu and Vehicle.fmu, standalone, in ``fmu_dir`` (built there first if ``build``, in
    the FMI version of the scenario's ``fmi``), their build records checked against ``scenario``
    (kind, FMI version, vehicle, contacts)."""
    check_supported(scenario)
    if build:
        build_standalone(build_standalone_fmus, scenario, Path(fmu_dir))
    kind = {"kind": FmuKind.STANDALONE.value, "fmi": scenario.run.fmi.standard}
    for name, wanted in (("Track.fmu", BuildRecord("Track", contacts=scenario.n_contacts, **kind)),
                         ("Vehicle.fmu", replace(BuildRecord.vehicle_of(scenario), **kind))):
        if not Path(fmu_dir, name).is_file():
            raise ScenarioError(f"--fmu-dir {str(fmu_dir)!r} holds no {name}")
        check_build(Path(fmu_dir, name), wanted)
    return Path(fmu_dir, "Track.fmu"), Path(fmu_dir, "Vehicle.fmu")


def standalone_subsystems(scenario: Scenario, fmu_dir: str | Path, build: bool) -> tuple[FMIInstance, FMIInstance]:
    """The standalone pair in ``fmu_dir`` (Track.fmu, Vehicle.fmu; built there first if
    ``build``), checked, parameterised for ``scenario`` and in initialisation mode.  A Python
    FMU, or one built for another vehicle or number of contacts, is refused by its build record;
    one built for other values of the build-time parameters by the FMU itself, naming the
    parameter."""
    track, vehicle = standalone_pair(scenario, fmu_dir, build)
    return open_pair(scenario, track, vehicle, input_mode_for(scenario))
