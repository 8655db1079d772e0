"""Vehicle.fmu: the paper's chain oscillator of N masses, or a general linear vehicle,
with a wheel-rail contact law.

Input u_rail [m]; outputs P [N] and w[1..N] [m].  What the FMU is, N or the general
vehicle's matrices, is read from the FMU's resources
(:data:`wheelrail.model.fmu_variables.VEHICLE_CONFIG`, written by the builder), so one script
serves every build and Vehicle FMUs of different builds can share a process.  The
parameters are mapped to scenario keys (:func:`wheelrail.model.fmu_parameters.vehicle_keys`)
and the vehicle is built as the in-process backend builds it.
"""
from __future__ import annotations

from wheelrail_fmu_bootstrap import forget_stale_packages

#: The project packages this FMU carries in its resources folder.
OWN_PACKAGES = ("fmu_src", "track_model", "vehicle_model", "wheelrail")
forget_stale_packages(OWN_PACKAGES)

# The imports below must follow the bootstrap above.  # noqa: E402
import dataclasses
import json
from pathlib import Path
from typing import Any, Mapping


from fmu_src.component_slave import ComponentSlave, input_semantics, scenario_default_experiment
from wheelrail.choices import parse_choice
from wheelrail.cosim.component import InputMode
from wheelrail.cosim.direct import vehicle_component
from wheelrail.model.assemble import vehicle_setup
from wheelrail.model.fmu_parameters import vehicle_keys
from wheelrail.model.fmu_variables import (
    LINEAR_CONFIG, VEHICLE_CONFIG, Value, linear_vehicle_variables, vehicle_variables,
)
from wheelrail.model.scenario import build
from wheelrail.model.vehicle_file import spec_from_config

#: Table 1's three masses: wheel, bogie, car body.
DEFAULT_MASSES = 3


def configured_vehicle(resources: str | None) -> dict[str, Any]:
    """The resources folder's config: {"n_masses": N} or {"linear": {...}}; N = 3 without one."""
    path = Path(resources, VEHICLE_CONFIG) if resources else None
    if path is None or not path.is_file():
        return {"n_masses": DEFAULT_MASSES}
    return json.loads(path.read_text())


class Vehicle(ComponentSlave):
    author = "wheelrail"
    description = (
        "Moving oscillator: a chain of N masses (mass 1 = wheel) joined by springs k[i] and "
        "dashpots c[i] (Fig. 2, Eqs. 7-17), integrated with Newmark's average-acceleration rule "
        "with the contact force implicit at the step end; contact permanent, linear or Hertz "
        "with loss of contact. Input u_rail [m]; outputs P [N] (contact force), w[1..N] [m]. "
        + input_semantics("u_rail")
    )
    default_experiment = scenario_default_experiment()

    def __init__(self, **kwargs) -> None:
        config = configured_vehicle(kwargs.get("resources"))
        linear = config.get(LINEAR_CONFIG)  # None: the chain
        self.spec = None if linear is None else spec_from_config(linear)
        table = vehicle_variables(int(config["n_masses"])) if linear is None else linear_vehicle_variables(linear)
        super().__init__(table, **kwargs)

    def make_component(self, p: Mapping[str, Value]):
        mode = parse_choice(InputMode, "input_mode", p["input_mode"])
        scenario = build(vehicle_keys(p))
        vehicle = None
        if self.spec is not None:  # the FMU's matrices; its `g` parameter when loads come from gravity
            spec = dataclasses.replace(self.spec, g=p["g"]) if "g" in p else self.spec
            vehicle = spec.linear_vehicle()
        return vehicle_component(vehicle_setup(scenario, vehicle=vehicle), mode)
