"""Track.fmu: the rail on a Pasternak-Winkler foundation under the moving wheel.

Input P [N]; outputs w0, z, u_rail = w0 + z [m].  The rail response is chosen by the
``track_model`` parameter from :data:`RAIL_RESPONSES`.
"""
from __future__ import annotations

from wheelrail_fmu_bootstrap import forget_stale_packages

#: The project packages this FMU carries in its resources folder.
OWN_PACKAGES = ("fmu_src", "cosim_component", "track_model", "vehicle_model")
forget_stale_packages(OWN_PACKAGES)

# The imports below must follow the bootstrap above.  # noqa: E402
from typing import Callable, Mapping

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from cosim_component import InputMode
from fmu_src.component_slave import ComponentSlave, input_semantics
from fmu_src.variables import TRACK_VARIABLES, Value, parse_choice
from track_model.component import RailResponse, TrackSetup, make_track_component
from track_model.irregularity import Corrugation, Irregularity, read_profile_csv
from track_model.params import TrackParams, check_speed
from track_model.realisation import dynamic_response  # imported now: see wheelrail_fmu_bootstrap
from vehicle_model.params import InitialState


def _quasi_static(params: TrackParams, v: float, preload: bool) -> RailResponse | None:
    return None  # TrackSetup's default: QuasiStaticResponse(alpha0(params, v))


def _dynamic(params: TrackParams, v: float, preload: bool) -> RailResponse:
    return dynamic_response(params, v, preload=preload)


#: track_model name -> factory(params, v, preload) of the rail response (None: quasi-static).
RAIL_RESPONSES: dict[str, Callable[[TrackParams, float, bool], RailResponse | None]] = {
    "quasi-static": _quasi_static,
    "dynamic": _dynamic,
}


def _irregularity(p: Mapping[str, Value]) -> Irregularity:
    if p["profile_file"]:
        return read_profile_csv(p["profile_file"])
    return Corrugation(e=p["e"], x_z1=p["x_z1"], x_z2=p["x_z2"], wavelength=p["wavelength"])


class Track(ComponentSlave):
    author = "wheelrail"
    description = (
        "Euler-Bernoulli rail on a Pasternak shear layer and a viscoelastic Winkler layer (Eq. 1) "
        "under the moving contact force P, with the rail irregularity z(v t) under the wheel. "
        "Input P [N]; outputs w0 [m] (rail deflection at the contact), z [m], u_rail = w0 + z [m]. "
        + input_semantics("P")
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.6, step_size=1e-4)
    input_name = "P"

    def __init__(self, **kwargs) -> None:
        super().__init__(TRACK_VARIABLES, **kwargs)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        if start_time != 0.0:
            self.log(f"start time {start_time} s: the wheel starts at x = 0 at t = 0", Fmi2Status.warning)

    def make_component(self, p: Mapping[str, Value]):
        params = TrackParams(**{name: p[name] for name in ("E", "I", "rho", "K0", "c", "G_P", "H_P")})
        v = check_speed(params, p["v"])
        irregularity = _irregularity(p)
        factory = RAIL_RESPONSES.get(p["track_model"])
        if factory is None:
            allowed = " | ".join(f'"{name}"' for name in RAIL_RESPONSES)
            raise ValueError(f"`track_model` must be one of {allowed}, got {p['track_model']!r}")
        preload = parse_choice(InitialState, "initial", p["initial"]) is InitialState.STATIC
        mode = parse_choice(InputMode, "input_mode", p["input_mode"])
        setup = TrackSetup(params, v, irregularity, factory(params, v, preload), hold=str(p["hold"]))
        return make_track_component(setup, mode)
