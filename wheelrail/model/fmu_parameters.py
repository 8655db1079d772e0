"""The scenario <-> FMU-parameter mapping of Track.fmu and Vehicle.fmu, both directions.

Each parameter row of :mod:`wheelrail.model.fmu_variables` names the scenario key it
carries; this module is the only code that turns a scenario into FMU parameter values
(FMU backend, SSP export) and FMU parameter values back into scenario keys (the slaves,
SSP import).  Where a row alone does not say it, the rule is written here once:

* Track ``e`` is the corrugation depth only when irregularity = "corrugation" (0 = smooth
  rail), and ``profile_file`` (absolute path) only when irregularity = "profile"; back
  from the FMU: a profile file gives "profile", e != 0 "corrugation", else "none";
* Track ``track_file`` is a user's file by absolute path, a shipped one by its bare name;
* Track ``initial`` is set only for a static start (its default is "rest");
* a Vehicle FMU of a vehicle file carries the file's matrices and loads: only the contact
  keys, ``initial`` and ``input_mode`` are set;
* ``input_mode`` is no scenario key: the coupling decides it;
* a Track FMU of several contacts carries the wheels' offsets a[2..n] (the vehicle's contact
  positions, ``Scenario.trailing``), which are no scenario key either (:func:`track_trailing`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

from ..cosim.component import InputMode
from .choices import InitialState, IrregularityKind
from .fmu_variables import (
    PARAMETER,
    Value,
    Var,
    track_variables,
    vehicle_variables,
)
from .irregularities import normalise_flats
from .scenario import Scenario

TRACK, VEHICLE = "Track", "Vehicle"  # component names and FMU model identifiers
#: Track parameters whose value depends on the irregularity kind (module docstring).
_IRREGULARITY_PARAMETERS = ("e", "profile_file")
#: Per-wheel flat keys: lists in the scenario, one parameter per contact in Track.fmu.
FLAT_KEYS = ("flat_length", "flat_depth", "flat_x0")
#: Vehicle parameters a vehicle-file FMU takes from the scenario.
VEHICLE_FILE_KEYS = ("C_H", "k_c", "contact", "initial")


def _plain(value: Any) -> Value:
    """An FMU start value: Enum members as their strings."""
    return value.value if hasattr(value, "value") else value


def _index(var: Var) -> int | None:
    """The 1-based index of an array element parameter (m[2] -> 2), else None."""
    _, bracket, rest = var.name.partition("[")
    return int(rest[:-1]) if bracket else None


def _values(rows: Iterable[Var], s: Scenario) -> dict[str, Value]:
    values: dict[str, Value] = {}
    for var in rows:
        if var.causality != PARAMETER or var.key is None:
            continue
        value = s.trailing if var.key == "trailing" else s.get(var.key)  # a[i]: no scenario key
        i = _index(var)
        if i is not None and var.key in FLAT_KEYS and i > len(value):
            value = (*value, *([0.0] * (i - len(value))))  # wheels without a flat
        values[var.name] = _plain(value[i - 1] if i is not None else value)
    return values


def track_parameters(s: Scenario, input_mode: InputMode) -> dict[str, Value]:
    """The Track FMU's parameter values for scenario ``s`` (its number of contacts)."""
    rows = [v for v in track_variables(s.n_contacts) if v.key not in ("initial", *_IRREGULARITY_PARAMETERS)]
    values = _values(rows, s)
    values["input_mode"] = input_mode.value
    values["e"] = s.irregularity.e if s.irregularity.kind == IrregularityKind.CORRUGATION else 0.0
    track_file = s.track.track_file  # a user's file by absolute path, like profile_file; a shipped one by name
    values["track_file"] = str(Path(track_file).resolve()) if track_file and Path(track_file).is_file() else track_file
    profiled = s.irregularity.kind == IrregularityKind.PROFILE
    values["profile_file"] = str(Path(s.irregularity.profile_file).resolve()) if profiled else ""
    if s.run.initial == InitialState.STATIC:
        values["initial"] = InitialState.STATIC.value
    return values


def vehicle_parameters(s: Scenario, input_mode: InputMode) -> dict[str, Value]:
    """The Vehicle FMU's parameter values for scenario ``s`` (a chain of its masses, or
    only the contact keys and ``initial`` for a vehicle file)."""
    rows = vehicle_variables(s.n_masses) if not s.vehicle.vehicle_file else [
        v for v in vehicle_variables(1) if v.key in VEHICLE_FILE_KEYS
    ]
    values = _values(rows, s)
    values["input_mode"] = input_mode.value
    return values


def parameters(s: Scenario, input_mode: InputMode) -> dict[str, dict[str, Value]]:
    """Both FMUs' parameter values, by component name."""
    return {TRACK: track_parameters(s, input_mode), VEHICLE: vehicle_parameters(s, input_mode)}


def _keys(rows: Iterable[Var], values: Mapping[str, Value]) -> dict[str, Any]:
    by_name = {v.name: v for v in rows}
    keys: dict[str, Any] = {}
    arrays: dict[str, dict[int, Value]] = {}
    for name, value in values.items():
        var = by_name.get(name)
        if var is None or var.causality != PARAMETER or var.key is None:
            continue
        i = _index(var)
        if i is None:
            keys[var.key] = value
        else:
            arrays.setdefault(var.key, {})[i] = value
    for key, items in arrays.items():
        keys[key] = [items[i] for i in sorted(items)]
    return keys


def track_trailing(values: Mapping[str, Value]) -> tuple[float, ...]:
    """The wheels' offsets a_i [m] of Track FMU parameter ``values`` (0 for wheel 1)."""
    n = 1 + sum(1 for name in values if name.startswith("a["))
    return (0.0, *(float(values[f"a[{i}]"]) for i in range(2, n + 1)))


def track_keys(values: Mapping[str, Value]) -> dict[str, Any]:
    """Scenario keys of Track FMU parameter ``values`` (see the module docstring; the
    offsets a[i] are :func:`track_trailing`'s)."""
    n = max(1, sum(1 for name in values if name.startswith("flat_length[")))
    rows = [v for v in track_variables(max(n, 2)) if v.key != "trailing"]  # the parameters of any n
    keys = _keys(rows, {k: v for k, v in values.items() if k not in _IRREGULARITY_PARAMETERS})
    if values.get("profile_file"):
        keys["irregularity"], keys["profile_file"] = IrregularityKind.PROFILE.value, values["profile_file"]
    elif values.get("e", 0.0) != 0.0:
        keys["irregularity"], keys["e"] = IrregularityKind.CORRUGATION.value, values["e"]
    elif values.get("psd"):
        keys["irregularity"] = IrregularityKind.PSD.value
    else:
        keys["irregularity"] = IrregularityKind.NONE.value
    flats = normalise_flats(*(keys.get(key, ()) for key in FLAT_KEYS))
    keys.update({key: list(value) for key, value in zip(FLAT_KEYS, flats)})
    return keys


def vehicle_keys(values: Mapping[str, Value]) -> dict[str, Any]:
    """Scenario keys of Vehicle FMU parameter ``values`` (the chain's m[i], k[i], c[i]
    become the lists m, k, c_vehicle)."""
    n = sum(1 for name in values if name.startswith("m["))
    keys = _keys(vehicle_variables(max(n, 1)), values)
    if n:  # a chain: N-1 springs and dashpots, none for a single mass
        keys.setdefault("k", [])
        keys.setdefault("c_vehicle", [])
    return keys
