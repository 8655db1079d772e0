"""A vehicle FMU exported by another tool: the scenario keys that bring it, and its map.

A scenario with ``vehicle_fmu = "path/to/Their.fmu"`` couples that FMU with Track.fmu instead
of a wheelrail vehicle (docs/vehicles.md, "Bring your own vehicle FMU")::

    vehicle_fmu = "Their.fmu"            # relative to the scenario file
    vehicle_fmu_P0 = 98100.0             # optional static load per wheel [N]; 0: from the FMU
    [vehicle_fmu_map]                    # how to read their FMU (every key optional)
    P = {name = "F_rail", sign = -1}     # their contact force (default "P"), N or convertible
    u_rail = {name = "z_rail", sign = -1}  # their rail input (default "u_rail"), m or convertible
    outputs = ["z_body", {name = "z_wheel", sign = -1}]   # recorded as w[1], w[2], ... [m]
    input_semantics = "sample"           # how it takes its input over a step (below)
    explicit = false                     # accept a warned first-order explicit coupling
    # several contacts: P = ["F1", "F2"], u_rail = ["z1", "z2"] (or "P[1]" = ..., "u_rail[1]" = ...)
    # and positions = [0.0, 2.5] (how far each wheel trails the first [m]); with FMI 3.0 arrays,
    # P = "F" names the array F of one element per contact, "F[2]" its second element
    [vehicle_fmu_parameters]
    m_body = 6875.0                      # start values set before initialisation

A name alone means sign +1.  ``sign = -1`` flips a variable whose positive direction is up:
wheelrail's convention is force positive in compression, displacements positive down.
``input_semantics`` is ``"sample"`` (standard FMI, the default: the input set at t is held over
[t, t + h]) or ``"step-end"`` (the FMU takes the input set before doStep(t, h) as its value at
t + h).  The scenario's own vehicle keys (:data:`IGNORED_KEYS`) are ignored.

This module only parses and validates (a one-line ScenarioError naming the key); what the FMU
itself declares is checked by :mod:`wheelrail.host.interface` before a run.
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from ..choices import Choice, parse_choice
from ..cosim.interface import FORCE, RAIL, displacement_names, per_contact
from ..errors import ScenarioError
from .fmu_variables import MAX_CONTACTS

#: The scenario keys of a vehicle FMU (left out of Scenario.to_dict when no FMU is set).
VEHICLE_FMU_KEYS = ("vehicle_fmu", "vehicle_fmu_map", "vehicle_fmu_parameters", "vehicle_fmu_P0")
#: The scenario's vehicle keys, which a vehicle FMU replaces.
IGNORED_KEYS = ("m", "k", "c_vehicle", "g", "gravity", "contact", "C_H", "k_c", "vehicle_file")
#: The table whose entries may be set one by one (``vehicle_fmu_parameters.NAME``, e.g. a sweep axis).
PARAMETERS_KEY = "vehicle_fmu_parameters"
MAP_KEY = "vehicle_fmu_map"

_MAP_KEYS = ("P", "u_rail", "outputs", "positions", "input_semantics", "explicit")
_INDEXED = re.compile(r"(P|u_rail)\[(\d+)\]")


class InputSemantics(Choice):
    """How a vehicle FMU takes the input value set before ``fmi2DoStep(t, h)``."""

    SAMPLE = "sample"  # standard FMI: the value at t, held over the step
    STEP_END = "step-end"  # the value at t + h (e.g. interpolated from the previous one)


@dataclass(frozen=True)
class Mapped:
    """One of their variables: wheelrail's value = ``sign`` x theirs (in SI units)."""

    name: str
    sign: float = 1.0


@dataclass(frozen=True)
class VehicleFmuMap:
    """The parsed ``[vehicle_fmu_map]``: per contact their force and rail input, the outputs
    recorded as w[1..n], the wheels' positions a_i [m], the FMU's input semantics and whether
    a first-order explicit coupling is accepted."""

    P: tuple[Mapped, ...] = (Mapped("P"),)
    u_rail: tuple[Mapped, ...] = (Mapped("u_rail"),)
    outputs: tuple[Mapped, ...] = ()
    positions: tuple[float, ...] = (0.0,)
    input_semantics: InputSemantics = InputSemantics.SAMPLE
    explicit: bool = False

    @property
    def n_contacts(self) -> int:
        return len(self.P)

    def variables(self) -> dict[str, tuple[Mapped, str]]:
        """wheelrail's name -> (their variable, the map entry naming it): P, u_rail (P[i],
        u_rail[i] for several contacts) and w[1..n]."""
        out: dict[str, tuple[Mapped, str]] = {}
        for base in (FORCE, RAIL):
            for name, m in zip(per_contact(base, self.n_contacts), getattr(self, base)):
                out[name] = (m, name)
        for i, (name, m) in enumerate(zip(displacement_names(len(self.outputs)), self.outputs), start=1):
            out[name] = (m, f"outputs[{i}]")
        return out


def _error(text: str, key: str = MAP_KEY) -> ScenarioError:
    return ScenarioError(f"scenario key `{key}`: {text}", key=key)


def _mapped(entry: str, value: Any) -> Mapped:
    if isinstance(value, str) and value:
        return Mapped(value)
    if isinstance(value, Mapping) and set(value) <= {"name", "sign"} and isinstance(value.get("name"), str) \
            and value["name"]:
        sign = value.get("sign", 1)
        if isinstance(sign, bool) or sign not in (1, -1):
            raise _error(f"`{entry}` sign must be 1 or -1, got {sign!r}")
        return Mapped(value["name"], float(sign))
    raise _error(f'`{entry}` must be a variable name or {{name = "...", sign = 1 | -1}}, got {value!r}')


def _per_contact(table: Mapping[str, Any], base: str, n: int) -> tuple[Mapped, ...]:
    """``base`` as one name, a list of names, or "base[i]" entries; the default name alone.
    One name for ``n`` > 1 contacts (``positions`` holds n) names an array (FMI 3.0) of n
    elements: its elements "name[1]".."name[n]"."""
    indexed = {int(m.group(2)): v for k, v in table.items() if (m := _INDEXED.fullmatch(k)) and m.group(1) == base}
    if base in table and indexed:
        raise _error(f"give either `{base}` or `{base}[i]` entries, not both")
    if indexed:
        if sorted(indexed) != list(range(1, len(indexed) + 1)):
            raise _error(f"`{base}[i]` entries must be numbered 1..n, got {sorted(indexed)}")
        return tuple(_mapped(f"{base}[{i}]", indexed[i]) for i in sorted(indexed))
    value = table.get(base, base)
    if isinstance(value, list):
        if not value:
            raise _error(f"`{base}` must name at least one variable")
        return tuple(_mapped(f"{base}[{i}]", v) for i, v in enumerate(value, start=1))
    array = _mapped(base, value)
    if n == 1:
        return (array,)
    return tuple(Mapped(f"{array.name}[{i}]", array.sign) for i in range(1, n + 1))


def _positions(value: Any, n: int) -> tuple[float, ...]:
    if value is None:
        if n > 1:
            raise _error(f"`positions` is required for {n} contacts: how far each wheel trails the first [m]")
        return (0.0,)
    ok = isinstance(value, list) and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in value)
    a = tuple(float(x) for x in value) if ok else ()
    if not ok or len(a) != n or a[0] != 0.0 or not all(map(math.isfinite, a)) or any(y <= x for x, y in zip(a, a[1:])):
        raise _error(f"`positions` must hold {n} distances in m, starting at 0 and increasing, got {value!r}")
    return a


def parse_map(table: Mapping[str, Any]) -> VehicleFmuMap:
    """The :class:`VehicleFmuMap` of a ``[vehicle_fmu_map]`` table (ScenarioError naming the entry)."""
    for key in table:
        if key not in _MAP_KEYS and not _INDEXED.fullmatch(key):
            raise _error(f"unknown entry `{key}`; allowed: {', '.join(_MAP_KEYS)}, P[i], u_rail[i]")
    positions = table.get("positions")
    n = len(positions) if isinstance(positions, list) and len(positions) > 1 else 1  # for an array name
    P, u = _per_contact(table, "P", n), _per_contact(table, "u_rail", n)
    if len(P) != len(u):
        raise _error(f"{len(P)} contact force(s) `P` but {len(u)} rail input(s) `u_rail`: one of each per contact")
    if len(P) > MAX_CONTACTS:
        raise _error(f"at most {MAX_CONTACTS} contacts, got {len(P)}")
    outputs = table.get("outputs", [])
    if not isinstance(outputs, list):
        raise _error(f"`outputs` must be a list of variables, got {outputs!r}")
    mapped_outputs = tuple(_mapped(f"outputs[{i}]", v) for i, v in enumerate(outputs, start=1))
    names = [m.name for m in (*P, *u, *mapped_outputs)]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise _error(f"each variable may be mapped once, `{twice[0]}` is mapped {names.count(twice[0])} times")
    try:
        semantics = parse_choice(InputSemantics, "input_semantics", table.get("input_semantics", "sample"))
    except ValueError as exc:
        raise _error(str(exc)) from None
    explicit = table.get("explicit", False)
    if not isinstance(explicit, bool):
        raise _error(f"`explicit` must be true or false, got {explicit!r}")
    return VehicleFmuMap(P, u, mapped_outputs, _positions(table.get("positions"), len(P)), semantics, explicit)


def check_parameters(table: Mapping[str, Any]) -> None:
    """Refuse start values that are not a number, a boolean or a string (ScenarioError)."""
    for name, value in table.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise _error(f"`{name}` must be finite, got {value!r}", PARAMETERS_KEY)
        if not isinstance(value, (int, float, str, bool)):
            raise _error(f"`{name}` must be a number, true/false or a string (a start value), got {value!r}",
                         PARAMETERS_KEY)


def check_static_load(P0: float) -> None:
    if not (math.isfinite(P0) and P0 >= 0):
        raise ScenarioError(f"scenario key `vehicle_fmu_P0` must be >= 0 N (0: from the FMU), got {P0!r}",
                            key="vehicle_fmu_P0")


# -- one entry of a table at a time (sweep axes over start values) ---------------------------
def split_entry(key: str) -> tuple[str, str] | None:
    """``("vehicle_fmu_parameters", "NAME")`` for the key ``vehicle_fmu_parameters.NAME``, else None."""
    table, dot, name = key.partition(".")
    return (table, name) if dot and table == PARAMETERS_KEY and name else None


def set_entry(data: dict[str, Any], key: str, value: Any) -> None:
    """``data[key] = value``, or for ``vehicle_fmu_parameters.NAME`` that one start value in a
    copy of the table (the other entries kept)."""
    entry = split_entry(key)
    if entry is None:
        data[key] = value
        return
    table = copy.deepcopy(dict(data.get(entry[0]) or {}))
    table[entry[1]] = value
    data[entry[0]] = table


def normalize_entry(key: str, value: Any, where: str) -> Any:
    """A start value given for ``vehicle_fmu_parameters.NAME`` (ScenarioError naming ``where``)."""
    try:
        check_parameters({split_entry(key)[1]: value})
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}", key=PARAMETERS_KEY) from None
    return value


def flatten_entries(table: Mapping[str, Any]) -> dict[str, Any]:
    """A sweep's [grid] or [random] with ``vehicle_fmu_parameters = {NAME = ...}`` (what TOML makes
    of the dotted key ``vehicle_fmu_parameters.NAME``) as the axes ``vehicle_fmu_parameters.NAME``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key == PARAMETERS_KEY and isinstance(value, Mapping):
            out.update({f"{PARAMETERS_KEY}.{name}": v for name, v in value.items()})
        else:
            out[key] = value
    return out
