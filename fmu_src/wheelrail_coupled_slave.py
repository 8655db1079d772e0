"""WheelRail.fmu: track and vehicle coupled by wheelrail's iterating master, in one FMU.

For hosts without a loop solver (libcosim, fmpy's simulate_fmu, ...): inside every
communication step the FMU runs :class:`wheelrail.cosim.coupled.CoupledSystem`, the
in-process backend of ``wheelrail run`` with the scenario's internal step.  The scenario it was built
from (the parameter defaults) is read from the resources (:data:`COUPLED_CONFIG`); the files its
keys name (the vehicle file shipped in the resources, the parameters ``profile_file`` and
``track_file``) are read by the FMU itself (:func:`fmu_src.parameter_files.read_parameter_files`).
"""
from __future__ import annotations

from wheelrail_fmu_bootstrap import forget_stale_packages

#: The project packages this FMU carries in its resources folder.
OWN_PACKAGES = ("fmu_src", "track_model", "vehicle_model", "wheelrail")
forget_stale_packages(OWN_PACKAGES)

# The imports below must follow the bootstrap above.  # noqa: E402
import json
from pathlib import Path
from typing import Any, Mapping

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from fmu_src.component_slave import ComponentSlave
from fmu_src.parameter_files import read_parameter_files
from wheelrail.model.coupled_variables import COUPLED_CONFIG, coupled_variables, keys_from_values
from wheelrail.model.assemble import coupled_system
from wheelrail.model.fmu_variables import Value
from wheelrail.model.scenario import build

import track_model.realisation  # noqa: F401,E402  imported now, not when first used: see wheelrail_fmu_bootstrap

DESCRIPTION = (
    "Railway vehicle-track interaction as one FMU: the rail on a Pasternak-Winkler foundation "
    "(Eq. 1) and the moving vehicle with Hertz contact, coupled inside the FMU by wheelrail's "
    "iterating master (coupling, update, tolerances: parameters), so hosts without a loop solver "
    "get the stable coupled solution. Each doStep(t, H) runs n = ceil(H/step) equal internal steps "
    "of H/n <= step (exactly H/step steps of the parameter step when H is a whole multiple of it); "
    "a coupling failure refuses the step (fmi2Discard), leaving the FMU at t. Input F_ext [N]: an external "
    "vertical force on the car body, held over each communication step at the value set at its "
    "start. Outputs: P [N], w0, z, u_rail, w[1..N] [m] and the coupling statistics."
)


def configured_scenario(resources: str | None) -> dict[str, Any]:
    """The build's scenario (a dict), its vehicle file resolved inside ``resources``."""
    config = json.loads(Path(resources, COUPLED_CONFIG).read_text())
    scenario = dict(config["scenario"])
    if config.get("vehicle_file"):
        scenario["vehicle_file"] = str(Path(resources, config["vehicle_file"]))
    return scenario


class WheelRail(ComponentSlave):
    author = "wheelrail"

    def __init__(self, **kwargs) -> None:
        self._base = configured_scenario(kwargs.get("resources"))
        scenario = build(self._base, read_parameter_files(self._base))
        super().__init__(coupled_variables(scenario), **kwargs)
        self.description = DESCRIPTION + f" Built from scenario {scenario.name!r}: {scenario.description}"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=scenario.run.tend,
                                                    step_size=scenario.run.step)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        if start_time != 0.0:
            self.log(f"start time {start_time} s: the wheel starts at x = 0 at t = 0", Fmi2Status.warning)
            return Fmi2Status.warning
        return None

    def make_component(self, p: Mapping[str, Value]):
        keys = keys_from_values(self._base, p)
        return coupled_system(build(keys, read_parameter_files(keys)))
