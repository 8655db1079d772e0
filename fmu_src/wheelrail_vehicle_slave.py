"""Vehicle.fmu: the paper's chain oscillator of N masses, or a general linear vehicle,
with a wheel-rail contact law.

Input u_rail [m]; outputs P [N] and w[1..N] [m].  What the FMU is, N or the general
vehicle's matrices, is read from the FMU's resources (:data:`fmu_src.variables.VEHICLE_CONFIG`,
written by the builder), so one script serves every build and Vehicle FMUs of different
builds can share a process.
"""
from __future__ import annotations

from wheelrail_fmu_bootstrap import forget_stale_packages

#: The project packages this FMU carries in its resources folder.
OWN_PACKAGES = ("fmu_src", "cosim_component", "track_model", "vehicle_model")
forget_stale_packages(OWN_PACKAGES)

# The imports below must follow the bootstrap above.  # noqa: E402
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from pythonfmu import DefaultExperiment

from cosim_component import InputMode
from fmu_src.component_slave import ComponentSlave, input_semantics
from fmu_src.variables import (
    LINEAR_CONFIG, VEHICLE_CONFIG, Value, linear_vehicle_variables, parse_choice, vehicle_variables,
)
from vehicle_model.component import VehicleSetup, make_vehicle_component
from vehicle_model.linear import LinearVehicle, chain_vehicle, gravity_loads
from vehicle_model.params import ChainParams, ContactParams, Gravity, InitialState, check_number

#: Table 1's three masses: wheel, bogie, car body.
DEFAULT_MASSES = 3


def configured_vehicle(resources: str | None) -> dict[str, Any]:
    """The resources folder's config: {"n_masses": N} or {"linear": {...}}; N = 3 without one."""
    path = Path(resources, VEHICLE_CONFIG) if resources else None
    if path is None or not path.is_file():
        return {"n_masses": DEFAULT_MASSES}
    return json.loads(path.read_text())


def configured_masses(resources: str | None) -> int:
    """The number of degrees of freedom the FMU was built for."""
    config = configured_vehicle(resources)
    linear = config.get(LINEAR_CONFIG)
    return len(linear["dofs"]) if linear else int(config["n_masses"])


def linear_vehicle(config: Mapping[str, Any], g: float | None) -> LinearVehicle:
    """The general linear vehicle of a build's config; G from gravity and ``g`` if not explicit."""
    M = np.array(config["M"], dtype=float)
    if config["G"] is not None:
        G = np.array(config["G"], dtype=float)
    else:
        G = gravity_loads(M, g, Gravity(config["gravity"]), config["wheel"])
    return LinearVehicle(M, np.array(config["C"], dtype=float), np.array(config["K"], dtype=float), G, config["wheel"])


class Vehicle(ComponentSlave):
    author = "wheelrail"
    description = (
        "Moving oscillator: a chain of N masses (mass 1 = wheel) joined by springs k[i] and "
        "dashpots c[i] (Fig. 2, Eqs. 7-17), integrated with Newmark's average-acceleration rule "
        "with the contact force implicit at the step end; contact permanent, linear or Hertz "
        "with loss of contact. Input u_rail [m]; outputs P [N] (contact force), w[1..N] [m]. "
        + input_semantics("u_rail")
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.6, step_size=1e-4)
    input_name = "u_rail"

    def __init__(self, **kwargs) -> None:
        config = configured_vehicle(kwargs.get("resources"))
        self.linear = config.get(LINEAR_CONFIG)  # None: the chain
        self.n_masses = configured_masses(kwargs.get("resources"))
        table = vehicle_variables(self.n_masses) if self.linear is None else linear_vehicle_variables(self.linear)
        super().__init__(table, **kwargs)

    def make_component(self, p: Mapping[str, Value]):
        contact = ContactParams(law=p["contact"], C_H=p["C_H"], k_c=p["k_c"])
        initial = parse_choice(InitialState, "initial", p["initial"])
        mode = parse_choice(InputMode, "input_mode", p["input_mode"])
        if self.linear is not None:
            g = check_number("g", p["g"], "m/s2") if "g" in p else None
            vehicle = linear_vehicle(self.linear, g)
            return make_vehicle_component(VehicleSetup(vehicle, contact, initial), mode)
        n = self.n_masses
        chain = ChainParams(
            m=tuple(p[f"m[{i}]"] for i in range(1, n + 1)),
            k=tuple(p[f"k[{i}]"] for i in range(1, n)),
            c=tuple(p[f"c[{i}]"] for i in range(1, n)),
            g=p["g"],
            gravity=p["gravity"],
        )
        return make_vehicle_component(VehicleSetup(chain_vehicle(chain), contact, initial), mode)
