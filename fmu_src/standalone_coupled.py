"""Build the standalone WheelRail.fmu: the C Track and Vehicle models coupled in C.

The FMU steps ``wr_coupled.c``: the standalone Track.fmu's and Vehicle.fmu's models (their C
sources and data as :mod:`fmu_src.standalone_build` writes them) with the wheel-rail loop
solved exactly inside each internal step.  Its variables are the Python WheelRail.fmu's
(:func:`wheelrail.model.coupled_variables.coupled_variables`: names, units, causalities);
each component gets its own table of values (its FMU's), every row fed from the WheelRail.fmu
variable of the same scenario key (``wr_track_from``, ``wr_vehicle_from``).  Kinds: a key a
component fixes at build time is fixed here too (fmi2Set* of another value is fmi2Error,
naming it and saying to rebuild), as is ``irregularity`` and any key neither component has;
the iteration's own keys (coupling, ordering, update, tolerances, relaxation, ...) are
accepted and have no effect: the C solve is exact (a Newton solve per step, not an
iteration), so ``iterations_last`` is 1 and ``unconverged_steps`` stays 0.
"""
from __future__ import annotations

from pathlib import Path
from wheelrail.model.build_record import BuildRecord
from wheelrail.model.choices import FIELD_CHOICES, FmiVersion, IrregularityKind
from wheelrail.model.coupled_variables import coupled_variables
from wheelrail.model.fmu_variables import PARAMETER
from wheelrail.model.scenario import Scenario
from wheelrail.model.scenario_keys import COUPLING, section_keys

from .standalone_build import (
    _BUILD, _FREE, _write_fmu, check_supported, track_data, track_table, vehicle_data, vehicle_table,
)
from .standalone_c_text import CVar, c_ints, c_table

#: Keys of wheelrail's coupling iteration: accepted, without effect on the exact C solve.
ITERATION_KEYS = tuple(section_keys(COUPLING).values())  # the coupling section's keys


def _coupled_name(row: CVar, names: set[str], scenario: Scenario) -> str | None:
    """The WheelRail.fmu variable a component's parameter row takes its value from."""
    var = row.var
    if var.causality != PARAMETER or row.kind == _BUILD:
        return None  # fixed in the component at its built value
    if var.name == "e" and scenario.irregularity.kind != IrregularityKind.CORRUGATION:
        return None  # the track's amplitude is 0 then (fmu_parameters.track_parameters)
    if var.name in names:
        return var.name
    _, bracket, index = var.name.partition("[")
    name = f"{var.key}{bracket}{index}" if var.key else None
    return name if name in names else None


def component_tables(scenario: Scenario) -> tuple[list[CVar], list[CVar]]:
    """The standalone Track.fmu's and Vehicle.fmu's tables of ``scenario``."""
    return track_table(scenario), vehicle_table(scenario)


def coupled_table(scenario: Scenario) -> tuple[list[CVar], list[int], list[int]]:
    """WheelRail.fmu's rows, and for each component row the index of its source row (-1: none)."""
    rows = coupled_variables(scenario)
    names = {v.name: i for i, v in enumerate(rows)}
    fed: dict[str, CVar] = {}  # coupled name -> the component row it feeds (its kind and choices)
    sources = []
    for table in component_tables(scenario):
        src = []
        for row in table:
            name = _coupled_name(row, set(names), scenario)
            src.append(names[name] if name else -1)
            if name and (name not in fed or row.kind == _FREE):
                fed[name] = row
        sources.append(src)
    table = []
    for var in rows:
        start = var.default
        if isinstance(start, (list, tuple)):  # an empty array key (one mass: no springs): no value to set
            start = 0.0
        if var.causality != PARAMETER:
            table.append(CVar(var, _FREE, start if start is not None else 0.0))
            continue
        if var.name in fed:
            kind, choices = fed[var.name].kind, fed[var.name].choices
        elif var.name in ("step", *ITERATION_KEYS) or var.name == "e":
            kind = _FREE
            choices = tuple(c.value for c in FIELD_CHOICES[var.name]) if var.name in FIELD_CHOICES else ()
        else:
            kind, choices = _BUILD, ((str(start),) if var.is_string else ())
        if var.is_string and start not in choices:
            choices = (*choices, str(start))
        table.append(CVar(var, kind, start, choices))
    return table, sources[0], sources[1]


def coupled_data(scenario: Scenario) -> str:
    """The C data of WheelRail.fmu: both components' data and tables, and their sources."""
    track, vehicle = component_tables(scenario)
    _, track_from, vehicle_from = coupled_table(scenario)
    return "".join([track_data(scenario), vehicle_data(scenario), c_table(track, "wr_track_vars"),
                    c_table(vehicle, "wr_vehicle_vars"), c_ints("wr_track_from", track_from),
                    c_ints("wr_vehicle_from", vehicle_from)])


def build_standalone_wheelrail(scenario: Scenario, dest: str | Path, fmi_version: FmiVersion | str = "2") -> Path:
    """Write the standalone WheelRail.fmu of ``scenario`` (file ``dest``; not for a scenario
    with another tool's vehicle FMU), FMI ``fmi_version`` ("2" | "3", or the FmiVersion)."""
    check_supported(scenario)
    table, _, _ = coupled_table(scenario)
    vehicle = BuildRecord.vehicle_of(scenario)
    record = BuildRecord("WheelRail", vehicle.vehicle, vehicle.n_dofs, vehicle.vehicle_digest,
                         contacts=scenario.n_contacts)
    description = (
        "Standalone C WheelRail.fmu (no Python at run time): the standalone Track.fmu's and Vehicle.fmu's "
        "models coupled inside the FMU, the wheel-rail loop solved exactly in each internal step (Newton on the "
        "contact equations, track and vehicle linear in P over a step, loss of contact). Each doStep(t, H) runs "
        "n = ceil(H/step) equal internal steps of H/n <= step; a contact system without a finite solution refuses "
        "the step (fmi2Discard). Input F_ext [N] on the car body, held over each communication step. Outputs: "
        f"P [N], w0, z, u_rail, w[1..N] [m] and the statistics. Built from scenario {scenario.name!r}: "
        f"{scenario.description}")
    return _write_fmu("WheelRail", Path(dest), table, coupled_data(scenario), scenario, description, record,
                      fmi_version)
