"""Track.fmu: the rail on a Pasternak-Winkler foundation under the moving wheel(s).

Input P [N]; outputs w0, z, u_rail = w0 + z [m] -- or, built for n contacts, P[i], w0[i],
z[i], u_rail[i] with the offsets a[2..n] as parameters.  The number of contacts is read from
the resources (:data:`TRACK_CONFIG`, written by the builder).  The parameters are mapped to
scenario keys (:func:`wheelrail.model.fmu_parameters.track_keys`) and the track is built as
the in-process backend builds it (:func:`wheelrail.model.assemble.track_setup`).  The files the
parameters ``profile_file`` and ``track_file`` name are read by the FMU itself when
initialisation ends (:func:`fmu_src.parameter_files.read_parameter_files`).
"""
from __future__ import annotations

from wheelrail_fmu_bootstrap import forget_stale_packages

#: The project packages this FMU carries in its resources folder.
OWN_PACKAGES = ("fmu_src", "track_model", "vehicle_model", "wheelrail")
forget_stale_packages(OWN_PACKAGES)

# The imports below must follow the bootstrap above.  # noqa: E402
import json
from pathlib import Path
from typing import Mapping

from pythonfmu.enums import Fmi2Status

from fmu_src.component_slave import ComponentSlave, input_semantics, scenario_default_experiment
from fmu_src.parameter_files import read_parameter_files
from wheelrail.choices import parse_choice
from wheelrail.cosim.component import InputMode
from wheelrail.cosim.direct import track_component
from wheelrail.model.assemble import track_setup
from wheelrail.model.fmu_parameters import FLAT_KEYS, track_keys, track_trailing
from wheelrail.model.irregularities import wheel_flats
from wheelrail.model.fmu_variables import TRACK_CONFIG, Value, track_variables
from wheelrail.model.scenario import build

import track_model.multi_contact  # noqa: F401,E402  imported now, not when first used: see wheelrail_fmu_bootstrap
import track_model.realisation  # noqa: F401,E402


def configured_contacts(resources: str | None) -> int:
    """The number of contacts the FMU was built for (1 without a config)."""
    path = Path(resources, TRACK_CONFIG) if resources else None
    if path is None or not path.is_file():
        return 1
    return int(json.loads(path.read_text())["contacts"])


class Track(ComponentSlave):
    author = "wheelrail"
    description = (
        "Euler-Bernoulli rail on a Pasternak shear layer and a viscoelastic Winkler layer (Eq. 1) "
        "under the moving contact force P, with the rail irregularity z(v t) under the wheel. "
        "Input P [N]; outputs w0 [m] (rail deflection at the contact), z [m], u_rail = w0 + z [m] "
        "(built for several contacts: P[i], w0[i], z[i], u_rail[i], wheel i a[i] m behind wheel 1, "
        "coupled through the rail). "
        + input_semantics("P")
    )
    default_experiment = scenario_default_experiment()

    def __init__(self, **kwargs) -> None:
        super().__init__(track_variables(configured_contacts(kwargs.get("resources"))), **kwargs)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        if start_time != 0.0:
            self.log(f"start time {start_time} s: the wheel starts at x = 0 at t = 0", Fmi2Status.warning)
            return Fmi2Status.warning
        return None

    def make_component(self, p: Mapping[str, Value]):
        mode = parse_choice(InputMode, "input_mode", p["input_mode"])
        keys = track_keys(p)
        # the flats live on the wheels: this FMU knows its contacts (a[i]), the scenario it builds does not
        flats = wheel_flats(*(keys.pop(key) for key in FLAT_KEYS), keys["wheel_radius"])
        scenario = build(keys, read_parameter_files(keys))
        return track_component(track_setup(scenario, track_trailing(p), flats), mode)
