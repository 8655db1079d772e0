"""WheelRail.fmu's variable table, from a scenario, and the scenario keys from its values.

Every model and coupling key of :class:`wheelrail.scenario.Scenario` is a parameter with
the scenario's value as default (except name, description, tend, backend and
vehicle_file, which the build fixes); the rows of keys the Track and Vehicle FMUs share
are taken from their tables, so names, units and descriptions match.  It lives in the model
layer beside the Track and Vehicle tables (the one scenario <-> WheelRail.fmu mapping), and is
shipped inside WheelRail.fmu, which carries the fmpy-free part of the wheelrail package.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

from ..choices import allowed
from ..cosim.coupled import STATS_OUTPUTS
from ..cosim.interface import FORCE, TRACK_OUTPUTS
from .choices import FIELD_CHOICES
from .fmu_parameters import FLAT_KEYS
from .fmu_variables import (
    CONTINUOUS, DISCRETE, FIXED, INPUT, OUTPUT, PARAMETER, Value, Var, contact_variables, displacement_variables,
    track_variables, vehicle_variables,
)
from .scenario import Scenario
from .vehicle_fmu import VEHICLE_FMU_KEYS

#: Resource file of WheelRail.fmu: {"scenario": {...}, "vehicle_file": NAME or null}.
COUPLED_CONFIG = "wheelrail_coupled_config.json"

#: Scenario keys the build fixes: not parameters (a vehicle FMU cannot be built in at all).
FIXED_KEYS = ("name", "description", "tend", "backend", "vehicle_file", "x_obs", *VEHICLE_FMU_KEYS)
_CHAIN_KEYS = ("m", "k", "c_vehicle", "gravity", "g")
_CONTACT_KEYS = ("C_H", "k_c", "contact")
#: (scenario key, unit, description) of the keys neither component FMU has.
_OWN: tuple[tuple[str, str | None, str], ...] = (
    ("irregularity", None, "Rail irregularity: {}; e, x_z1, x_z2, wavelength apply to \"corrugation\", "
                           "profile_file to \"profile\""),
    ("initial", None, "Start: {} (zero deflections and velocities, the paper; or static equilibrium "
                      "of vehicle and track)"),
    ("step", "s", "Internal step of the master [s] (> 0); a host communication step must be a whole "
                  "multiple of it"),
    ("coupling", None, 'Coupling scheme: {} (step iteration with rollback, or loop solve at each point)'),
    ("ordering", None, "Exchange order: {}"),
    ("update", None, "Interface update: {}"),
    ("rtol", None, "Relative tolerance of the coupling iteration (-)"),
    ("atol_P", "N", "Absolute tolerance on the contact force"),
    ("atol_u", "m", "Absolute tolerance on the rail displacement (Jacobi ordering)"),
    ("max_iterations", None, "Maximum coupling iterations per internal step (>= 1)"),
    ("omega", None, "Relaxation factor: constant (relaxation) or initial (aitken, iqn-ils), in (0, 1]"),
    ("reuse", None, "IQN-ILS: number of previous steps whose secant data are reused (>= 0)"),
    ("extrapolation", None, "Order of the prediction of the interface value from past steps: 0, 1 or 2"),
    ("on_nonconvergence", None, "A non-converged internal step: {} (refuse the communication step "
                                "with fmi2Discard, or accept it and count it in unconverged_steps)"),
)
_STATS = {
    "iterations_last": "Coupling iterations of the last internal step",
    "iterations_total": "Coupling iterations of all internal steps so far",
    "steps": "Internal steps taken so far",
    "unconverged_steps": 'Internal steps accepted without convergence (on_nonconvergence = "warn")',
}


def _choices(key: str) -> str:
    return allowed(FIELD_CHOICES[key])


def coupled_variables(scenario: Scenario) -> tuple[Var, ...]:
    """Parameters (defaults from ``scenario``), input F_ext and the outputs."""
    # every key, those its track file gives too (to_dict leaves them out)
    s = {**(scenario.track.file_values or {}), **scenario.to_dict()}
    n, general = scenario.n_masses, bool(scenario.vehicle.vehicle_file)
    rows = [replace(var, name=var.key, default=s[var.key]) for var in track_variables(2)  # any n's parameters
            if var.causality == PARAMETER and var.key not in (None, "initial", "trailing", *FLAT_KEYS)]
    track = {v.name: v for v in track_variables(scenario.n_contacts)}  # the flats: one per wheel
    for key in FLAT_KEYS:
        values = s[key]
        rows += [replace(track[f"{key}[{i}]"], default=float(values[i - 1]) if i <= len(values) else 0.0)
                 for i in range(1, scenario.n_contacts + 1)]
    for var in vehicle_variables(max(n, 1)):
        _, _, index = var.name.partition("[")
        if var.key in _CONTACT_KEYS or (not general and var.key in _CHAIN_KEYS):
            default = s[var.key][int(index[:-1]) - 1] if index else s[var.key]
            rows.append(replace(var, name=var.key + ("[" + index if index else ""), default=default))
    for key, unit, text in _OWN:
        default = s[key]
        if isinstance(default, float) or key in ("rtol", "atol_P", "atol_u", "omega", "step"):
            default = float(default)
        rows.append(Var(key, PARAMETER, FIXED, unit, text.format(_choices(key)) if key in FIELD_CHOICES else text,
                        default, key=key))
    done = ({r.name.partition("[")[0] for r in rows} | set(FIXED_KEYS)
            | ({"m", "k", "c_vehicle", "gravity", "g"} if general else set()))
    for key in (k for k in s if k not in done):  # keys added to Scenario later: plain rows
        rows.append(Var(key, PARAMETER, FIXED, None, f"Scenario key `{key}` (see wheelrail.model.scenario)", s[key],
                        key=key))
    body = ("mass N, the top of the chain" if not general
            else f"DOF {scenario.body_dof() + 1}, the vehicle file's `body`")
    rows.append(Var("F_ext", INPUT, CONTINUOUS, "N",
                    f"External vertical force on the car body ({body}), positive down; the value set at "
                    "communication point t is held over the step to t + H", 0.0))
    m = scenario.n_contacts  # the names of Track.fmu and Vehicle.fmu, as outputs
    behind = tuple(f"{a:g} m" for a in scenario.trailing)
    for quantity in (FORCE, *TRACK_OUTPUTS):
        rows += contact_variables(quantity, OUTPUT, m, behind=behind)
    rows += displacement_variables(tuple(f"Displacement of vehicle DOF {i}, positive down" for i in range(1, n + 1)))
    rows += [Var(name, OUTPUT, DISCRETE, None, _STATS[name], integer=True) for name in STATS_OUTPUTS]
    return tuple(rows)


def keys_from_values(base: Mapping[str, Any], values: Mapping[str, Value]) -> dict[str, Any]:
    """The scenario keys ``base`` with the parameter ``values`` (the array elements k[i] as lists)."""
    data = dict(base)
    arrays: dict[str, dict[int, Value]] = {}
    for name, value in values.items():
        if name == "F_ext":
            continue
        key, _, index = name.partition("[")
        if index:
            arrays.setdefault(key, {})[int(index[:-1])] = value
        else:
            data[key] = value
    for key, items in arrays.items():
        data[key] = [items[i] for i in sorted(items)]
    return data
