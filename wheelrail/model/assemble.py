"""A scenario's physics: the track and vehicle setups, the in-process subsystems and the
coupled system, built the same way for ``wheelrail run --backend direct``, for the slaves
inside the FMUs and for WheelRail.fmu."""
from __future__ import annotations

from functools import partial

from track_model.track import QuasiStaticResponse, TrackSetup
from vehicle_model.linear import LinearVehicle
from vehicle_model.load import ExtraLoad
from vehicle_model.vehicle import VehicleSetup

from ..cosim.component import InputMode
from ..cosim.coupled import CoupledSetup, CoupledSystem
from ..cosim.coupling.config import CouplingMode
from ..cosim.direct import DirectSubsystem, direct_pair
from ..cosim.master import RunPlan
from ..errors import ScenarioError
from .choices import InitialState, TrackModel
from .scenario import Scenario


def input_mode_for(scenario: Scenario) -> InputMode:
    """Step iteration needs STEP_END inputs; the loop solve needs SAMPLE (feedthrough)."""
    return InputMode.STEP_END if scenario.coupling.mode == CouplingMode.ITERATE else InputMode.SAMPLE


def track_setup(scenario: Scenario, trailing: tuple[float, ...] | None = None,
                flats: tuple | None = None) -> TrackSetup:
    """The track of ``scenario``: quasi-static (Eq. 5), dynamic (the moving Green's function,
    fitted once per (track, v) and cached) or discrete (:func:`discrete_response`), with its
    irregularity under the wheels at the vehicle's contact positions (or at ``trailing``, a
    Track FMU's own a[i]), and the wheels' flats (the scenario's, or ``flats``, a Track FMU's own)."""
    response = None  # several contacts on the quasi-static track: TrackSetup's own
    preload = scenario.run.initial == InitialState.STATIC
    trailing = scenario.trailing if trailing is None else tuple(trailing)
    if scenario.track.track_model == TrackModel.QUASI_STATIC and len(trailing) == 1:
        response = QuasiStaticResponse(scenario.alpha0)  # Eq. 5, the scenario's alpha(0; v), not a second one
    elif scenario.track.track_model == TrackModel.DYNAMIC and len(trailing) == 1:
        from track_model.realisation import dynamic_response  # the vector fit pulls in more scipy

        response = dynamic_response(scenario.track.params, scenario.track.speed, preload=preload)
    elif scenario.track.track_model == TrackModel.DISCRETE:
        response = discrete_response(scenario, trailing)
    elif scenario.track.track_model == TrackModel.DYNAMIC:
        from track_model.multi_contact import dynamic_multi_response

        from .fit_cache import cached_fit  # the far offsets' fits take seconds: kept on disk

        params, tol = scenario.track.params, scenario.track.coupling_tol
        check_dynamic_contacts(scenario, trailing)
        response = dynamic_multi_response(params, scenario.track.speed, trailing, preload=preload, coupling_tol=tol,
                                          fit=cached_fit)
    return TrackSetup(
        scenario.track.params, scenario.track.speed, scenario.irregularity.model, response, scenario.track.track_hold,
        trailing,
        scenario.irregularity.wheel_flats() if flats is None else tuple(flats),
    )


def discrete_response(scenario: Scenario, trailing: tuple[float, ...] | None = None):  # noqa: ANN201
    """The discrete track's moving-load response (track_model.discrete.moving) for the scenario's
    wheels (or ``trailing``), wheel 1 at ``bay_x0`` past a sleeper at t = 0, its ring modes set
    up once per track (:func:`wheelrail.model.fit_cache.cached_ring_modes`)."""
    from track_model.discrete.moving import DiscreteMovingResponse

    from .fit_cache import cached_ring_modes

    trailing = scenario.trailing if trailing is None else tuple(trailing)
    return DiscreteMovingResponse(cached_ring_modes(scenario.track.discrete), scenario.track.v,
                                  scenario.track.bay_x0, trailing, preload=scenario.run.initial == InitialState.STATIC)


def check_dynamic_contacts(scenario: Scenario, trailing: tuple[float, ...] | None = None) -> None:
    """Refuse, before any fit, wheels the dynamic track cannot couple: a coupling that can be
    neither fitted nor dropped at ``coupling_tol`` (ScenarioError naming the key)."""
    trailing = scenario.trailing if trailing is None else tuple(trailing)
    if scenario.track.track_model != TrackModel.DYNAMIC or len(trailing) == 1:
        return
    from track_model.multi_contact import check_offsets

    try:
        check_offsets(scenario.track.params, scenario.track.speed, trailing, scenario.track.coupling_tol)
    except ValueError as exc:
        raise ScenarioError(
            f"scenario key `coupling_tol` = {scenario.track.coupling_tol:g}: the dynamic track cannot couple these "
            "wheels: "
            f"{exc} (raise `coupling_tol`, or use track_model = \"quasi-static\")", key="coupling_tol") from None


def vehicle_setup(
    scenario: Scenario, extra: ExtraLoad | None = None, vehicle: LinearVehicle | None = None
) -> VehicleSetup:
    """The vehicle of ``scenario`` (or ``vehicle`` instead of the scenario's own), with an
    optional external load on one DOF."""
    return VehicleSetup(vehicle or scenario.vehicle.linear, scenario.contact.params, scenario.run.initial, extra)


def direct_subsystems(
    scenario: Scenario, extra: ExtraLoad | None = None
) -> tuple[DirectSubsystem, DirectSubsystem]:
    """The in-process backend: the physics the FMUs wrap, without FMI (``extra``: an
    external load on one vehicle DOF, as WheelRail.fmu's F_ext)."""
    return direct_pair(track_setup(scenario), vehicle_setup(scenario, extra), input_mode_for(scenario))


def run_plan(scenario: Scenario) -> RunPlan:
    """The master's plan for ``scenario``: its outputs, coupling and time grid 0..tend."""
    return RunPlan(
        n_dofs=scenario.n_masses, config=scenario.coupling.config, t0=0.0, t_end=scenario.run.tend,
        h=scenario.run.step, P_scale=scenario.P0, u_scale=scenario.w_static, n_contacts=scenario.n_contacts,
    )


def coupled_system(scenario: Scenario, t0: float = 0.0) -> CoupledSystem:
    """What WheelRail.fmu runs: the in-process pair coupled inside, F_ext on the body."""
    setup = CoupledSetup(
        subsystems=partial(direct_subsystems, scenario), config=scenario.coupling.config, h=scenario.run.step,
        P_scale=scenario.P0, u_scale=scenario.w_static, n_dofs=scenario.n_masses, body_dof=scenario.body_dof(),
        n_contacts=scenario.n_contacts,
    )
    return CoupledSystem(setup, t0)
