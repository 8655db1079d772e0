"""Checks before a run: does each FMU fit the coupling and the scenario?

:func:`check_track_interface` and :func:`check_vehicle_interface` refuse an FMU whose
coupling variables do not fit (missing, wrong causality or type, missing or wrong unit),
that lacks a parameter the scenario sets, or that cannot save its state when the step
iteration needs it.  :func:`check_build` refuses a wheelrail FMU built for another vehicle
(its build record, :mod:`wheelrail.model.build_record`).  For another tool's vehicle FMU
(``vehicle_fmu``), :func:`check_vehicle_fmu_interface` checks its ``[vehicle_fmu_map]`` and start
values against its modelDescription (units convertible to N and m, ModelStructure feedthrough,
state save) and :func:`check_vehicle_fmu_coupling` whether the coupling mode can drive it.  Each
raises a one-line :class:`~wheelrail.errors.InterfaceError` naming the FMU file and the variable.

FMI 3.0 FMUs are checked as FMI 2.0 ones, their names resolved onto array elements
(:mod:`wheelrail.host.variables`): Float64 for Real, and each array of the size the scenario
needs; :func:`check_fmi_version` refuses an FMU of the other FMI version than the run's, and
:func:`check_fmi2_host` one that a host loading FMI 2.0 only (libcosim) would crash on.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..cosim.interface import force_names, rail_names
from ..errors import InterfaceError
from ..model.build_record import BuildRecord, model_description_root
from ..model.fmu_variables import (
    displacement_variables,
    track_interface,
    vehicle_interface,
)
from .fmi_instance import is_fmi3
from .variables import FLOAT_TYPES, Element, NameProblem, array_size, element, whole_arrays

log = logging.getLogger(__name__)

def _coupling(rows: Iterable[Any]) -> dict[str, tuple[str, str]]:
    """name -> (causality, unit) of coupling variables (rows of wheelrail.model.fmu_variables)."""
    return {v.name: (v.causality, v.unit) for v in rows}


def _check_interface(
    md: Any, role: str, required: Mapping[str, tuple[str, str]], needs_state: bool, parameters: Iterable[str]
) -> None:
    label = f"{role} FMU {md.modelName!r}"
    variables = {v.name: v for v in md.modelVariables}
    why = _array_sizes(variables, required)
    if why is not None:
        raise InterfaceError(f"{label}: {why}")
    for name, (causality, unit) in required.items():
        try:
            var = element(variables, name).variable
        except NameProblem:
            raise InterfaceError(f"{label} has no {causality} `{name}` [{unit}], which the coupling needs") from None
        if var.causality != causality:
            raise InterfaceError(f"{label}: `{name}` must be an {causality}, is {var.causality}")
        if var.type not in FLOAT_TYPES:
            raise InterfaceError(f"{label}: `{name}` must be Real, is {var.type}")
        if var.unit is None:
            raise InterfaceError(f"{label}: `{name}` has no unit; the coupling needs {unit!r}")
        if var.unit != unit:
            raise InterfaceError(f"{label}: `{name}` has unit {var.unit!r}; the coupling needs {unit!r}")
    for name in parameters:
        try:
            var = element(variables, name).variable
        except NameProblem:
            var = None
        if var is None or var.causality != "parameter":
            raise InterfaceError(f"{label} has no parameter `{name}`, which the scenario sets")
    if needs_state and not (md.coSimulation and md.coSimulation.canGetAndSetFMUstate):
        raise InterfaceError(f'{label} cannot get and set its state, which coupling = "iterate" needs')


def _array_sizes(variables: Mapping[str, Any], names: Iterable[str]) -> str | None:
    """Why an FMI 3.0 array variable does not hold exactly the elements the coupling names (``P``
    of 3 elements where the scenario has 2 contacts, P[1] and P[2]), naming both sides."""
    wanted: dict[str, int] = {}
    for name in names:
        base = name.split("[", 1)[0]
        if array_size(variables.get(base)) is not None:
            wanted[base] = wanted.get(base, 0) + 1
    for base, count in wanted.items():
        size = array_size(variables[base])
        if size != count:
            return (f"`{base}` is an array of {size} element(s), the scenario needs {count} "
                    f"(`{base}` for one contact, `{base}[1]`..`{base}[n]` for n)")
    return None


def check_fmi_version(md: Any, path: str | Path, wanted: str) -> None:
    """Refuse an FMU whose modelDescription's fmiVersion is not ``wanted`` ("2.0" | "3.0"),
    naming both sides."""
    have = "3.0" if is_fmi3(md) else str(md.fmiVersion)
    if have != wanted:
        flag = "--fmi 3" if wanted == "3.0" else "--fmi 2 (the default)"
        raise InterfaceError(f"{Path(path).name} is an FMI {have} FMU, the run needs an FMI {wanted} FMU ({flag})")


def check_track_interface(
    model_description: Any, needs_state: bool = False, parameters: Iterable[str] = (), n_contacts: int = 1,
) -> None:
    """Refuse a track FMU without input P [N] and outputs w0, z, u_rail [m] (each per contact
    for several; fmpy's ModelDescription), without ``parameters``, or without state
    save/restore if needed."""
    _check_interface(model_description, "track", _coupling(track_interface(n_contacts)), needs_state, parameters)


def check_vehicle_interface(
    model_description: Any,
    n_dofs: int | None = None,
    needs_state: bool = False,
    parameters: Iterable[str] = (),
    n_contacts: int = 1,
) -> None:
    """Refuse a vehicle FMU without input u_rail [m], output P [N] (each per contact for
    several) and, given ``n_dofs``, outputs w[1..n_dofs] [m]; without ``parameters``; or
    without state save/restore if ``needs_state``.  Raises :class:`InterfaceError` naming
    the variable."""
    required = _coupling(vehicle_interface(n_contacts))
    required.update(_coupling(displacement_variables(("",) * (n_dofs or 0))))  # w[i]: causality, unit
    _check_interface(model_description, "vehicle", required, needs_state, parameters)


def read_build_record(fmu: str | Path) -> BuildRecord | None:
    """The build record in an FMU's modelDescription.xml (None: not built by wheelrail)."""
    path = Path(fmu)
    return BuildRecord.from_model_description(model_description_root(path, path.name, InterfaceError))


def check_build(fmu: str | Path, wanted: BuildRecord, source: str | None = None) -> None:
    """Refuse ``fmu`` unless its build record fits ``wanted`` (InterfaceError naming both).
    A record of other sources (``source``: the digest of this installation's) only warns:
    the FMU carries its own code and is consistent with itself."""
    path = Path(fmu)
    record = read_build_record(path)
    if record is None:
        raise InterfaceError(
            f"{path} has no wheelrail build record, so what it was built for is unknown: "
            "rebuild it with `wheelrail build` (or drop --fmu-dir)"
        )
    why = record.mismatch(wanted)
    if why is not None:
        raise InterfaceError(f"{path} does not fit the scenario: {why}")
    if source is not None and record.source != source:
        log.warning("%s was built from other wheelrail sources (%s, this installation: %s)", path, record.source,
                    source)


#: Hosts here that load FMI 2.0 FMUs only: libcosim (libcosimpy 0.0.6) says "Unsupported FMI
#: version" and returns a NULL slave, on which libcosimpy's next call segfaults (its issue #741).
FMI2_ONLY_HOSTS = ("libcosim",)


def check_fmi2_host(fmu: bytes | str | Path, what: str, host: str = "libcosim") -> None:
    """Refuse, in one line, to hand an FMI 3.0 FMU (``fmu``: its path or bytes; ``what`` names it)
    to ``host``, which loads FMI 2.0 only (:data:`FMI2_ONLY_HOSTS`): use the FMI 2.0 kind."""
    version = model_description_root(fmu, what, InterfaceError).get("fmiVersion", "")
    if not version.startswith("2."):
        raise InterfaceError(f"{what} is an FMI {version} FMU; {host} runs FMI 2.0 FMUs only: use the FMI 2.0 "
                             "kind (--fmi 2, the default)")


def check_contact_positions(
    track_name: str, track_offsets: tuple[float, ...], vehicle_name: str, vehicle_offsets: tuple[float, ...],
) -> None:
    """Refuse a track whose contacts are not where the vehicle's wheels are: the counts and
    the offsets a_i [m] behind the leading wheel must agree (to 1e-9 m), naming both."""
    if len(track_offsets) != len(vehicle_offsets):
        raise InterfaceError(
            f"{track_name} has {len(track_offsets)} contact(s), {vehicle_name} {len(vehicle_offsets)} wheel(s)"
        )
    if any(abs(a - b) > 1e-9 for a, b in zip(track_offsets, vehicle_offsets)):
        raise InterfaceError(
            f"{track_name}'s contacts trail the first by {list(track_offsets)} m, {vehicle_name}'s wheels by "
            f"{list(vehicle_offsets)} m"
        )


def vehicle_offsets(model_description: Any) -> tuple[float, ...]:
    """The wheels' offsets a_i [m] a vehicle FMU declares: calculated parameters a[2..n] (FMI
    2.0), or an FMI 3.0 array ``a`` of all n (a_1 = 0); one wheel at 0 without them."""
    variables = {v.name: v for v in model_description.modelVariables}
    if array_size(variables.get("a")) is not None:
        return tuple(float(x) for x in str(variables["a"].start).split())
    found = {name: v for name, v in variables.items() if name.startswith("a[")}
    n = 1 + len(found)
    return (0.0, *(float(found[f"a[{i}]"].start) for i in range(2, n + 1)))


# -- a vehicle FMU from another tool (wheelrail.model.vehicle_fmu) ---------------------------
#: SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of what the coupling exchanges.
_SI = {"N": (1, 1, -2, 0, 0, 0, 0, 0), "m": (0, 1, 0, 0, 0, 0, 0, 0)}
_SI_TEXT = {"N": "kg.m/s2", "m": "m"}


@dataclass(frozen=True)
class Conversion:
    """One of their variables in wheelrail's terms: ours = scale x theirs + shift (sign and unit)."""

    theirs: str
    scale: float
    shift: float = 0.0


@dataclass(frozen=True)
class ForeignInterface:
    """What a vehicle FMU from another tool offers the coupling: its mapped variables (by
    wheelrail's name: P, u_rail or P[i], u_rail[i], and w[i]), whether every contact force
    depends directly on its rail input (ModelStructure), and whether it can save its state."""

    label: str
    variables: dict[str, Conversion]
    feedthrough: bool
    state_save: bool
    no_feedthrough: str = ""  # the first force without it, in words


def unit_conversion(md: Any, label: str, var: Any, entry: str, si: str) -> tuple[float, float]:
    """(factor, offset) from their unit to ``si`` ("N" or "m"), or InterfaceError."""
    if var.unit is None:
        raise InterfaceError(f"{label}: `{var.name}` ({entry}) has no unit; the coupling needs {si!r}")
    unit = next((u for u in md.unitDefinitions if u.name == var.unit), None)
    if unit is None or unit.baseUnit is None:
        if var.unit == si:
            return 1.0, 0.0
        raise InterfaceError(f"{label}: `{var.name}` ({entry}) has unit {var.unit!r}, which its UnitDefinitions do "
                             f"not define; the coupling needs {si!r} or a declared unit convertible to it")
    b = unit.baseUnit
    if (b.kg, b.m, b.s, b.A, b.K, b.mol, b.cd, b.rad) != _SI[si]:
        raise InterfaceError(f"{label}: `{var.name}` ({entry}) has unit {var.unit!r}, not convertible to {si!r} "
                             f"({_SI_TEXT[si]})")
    return float(b.factor), float(b.offset)


def _depends(md: Any, output: Any, input_var: Any) -> bool:
    """Whether ModelStructure's Outputs declare the variable ``output`` to depend directly on the
    variable ``input_var`` (no ``dependencies`` attribute: on every input, as FMI says; an FMI
    3.0 array depends on an array as a whole)."""
    unknown = next((u for u in md.outputs if u.variable is output), None)
    if unknown is None:
        return False  # not listed: nothing declared
    return unknown.dependencies is None or any(v is input_var for v in unknown.dependencies)


_INTEGERS = ("Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
_TYPES = {"Real": (int, float), "Float64": (int, float), "Float32": (int, float), "Boolean": (bool,),
          "String": (str,), **{t: (int,) for t in _INTEGERS}}


def _mapped_variable(variables: Mapping[str, Any], label: str, name: str, causality: str, what: str,
                     contacts: str = "") -> Element:
    """The Element a map entry names (``what``: the entry, ``contacts``: how many there are, for
    a message on an array's elements), checked for causality and type; InterfaceError otherwise."""
    try:
        e = element(variables, name)
    except NameProblem as exc:
        if str(exc) == f"no variable `{name}`":
            raise InterfaceError(f"{label} has no {causality} `{name}` ({what}), which the coupling needs") from None
        raise InterfaceError(f"{label}: {exc} ({what}{contacts})") from None
    var = e.variable
    if var.causality != causality:
        raise InterfaceError(f"{label}: `{name}` ({what}) must be an {causality}, is {var.causality}")
    if var.type not in FLOAT_TYPES:
        raise InterfaceError(f"{label}: `{name}` ({what}) must be Real, is {var.type}")
    return e


def check_vehicle_fmu_interface(md: Any, label: str, vmap: Any, parameters: Mapping[str, Any]) -> ForeignInterface:
    """Check a vehicle FMU from another tool (FMI 2.0 or 3.0) against its ``[vehicle_fmu_map]``
    (a :class:`~wheelrail.model.vehicle_fmu.VehicleFmuMap`) and its start values: each mapped
    variable (a scalar, or an element of an FMI 3.0 array) exists, is Real, has the right
    causality and a unit convertible to N (forces) or m (rail inputs, outputs); the forces and
    rail inputs cover each array they touch (one element per contact); each start value names a
    parameter of its type.  Returns how to convert and what the FMU declares; a one-line
    InterfaceError naming the variable otherwise."""
    if md.coSimulation is None:
        raise InterfaceError(f"{label} has no co-simulation interface (FMI 2.0 or 3.0 co-simulation is needed)")
    variables = {v.name: v for v in md.modelVariables}
    found: dict[str, Conversion] = {}
    elements: dict[str, Element] = {}
    forces, rail = force_names(vmap.n_contacts), rail_names(vmap.n_contacts)
    for ours, (mapped, entry) in vmap.variables().items():
        causality = "input" if ours in rail else "output"
        si = "N" if ours in forces else "m"
        what = f"[vehicle_fmu_map] {entry}"
        contacts = f"; {vmap.n_contacts} contact(s)" if ours in (*forces, *rail) and vmap.n_contacts > 1 else ""
        e = elements[ours] = _mapped_variable(variables, label, mapped.name, causality, what, contacts)
        factor, offset = unit_conversion(md, label, e.variable, what, si)
        found[ours] = Conversion(mapped.name, mapped.sign * factor, mapped.sign * offset)
    for group, key in ((forces, "P"), (rail, "u_rail")):
        why = whole_arrays({found[n].theirs: elements[n] for n in group})
        if why is not None:
            raise InterfaceError(f"{label}: [vehicle_fmu_map] {key}: {why}, one per contact "
                                 f"({vmap.n_contacts} contact(s))")
    for name, value in parameters.items():
        try:
            var = element(variables, name).variable
        except NameProblem:
            var = None
        if var is None or var.causality != "parameter":
            raise InterfaceError(f"{label} has no parameter `{name}`, which [vehicle_fmu_parameters] sets")
        if not isinstance(value, _TYPES.get(var.type, ())) or (var.type != "Boolean" and isinstance(value, bool)):
            raise InterfaceError(f"{label}: parameter `{name}` is {var.type}; [vehicle_fmu_parameters] gives {value!r}")
    missing = ""
    for P, u in zip(forces, rail):
        if not _depends(md, elements[P].variable, elements[u].variable):
            missing = missing or (f"`{found[P].theirs}` ({P}) does not depend directly on `{found[u].theirs}` "
                                  f"({u}) in its ModelStructure")
    return ForeignInterface(label, found, not missing, bool(md.coSimulation.canGetAndSetFMUstate), missing)


def check_vehicle_fmu_coupling(fi: ForeignInterface, vmap: Any, iterate: bool) -> bool:
    """Refuse, in one line naming the FMU and the variable, a coupling the vehicle FMU cannot
    support; True when it gets the explicit first-order coupling its map accepts.

    * iterate (step iteration with rollback) needs a state save and an FMU that takes its input
      as the step-end value: over one that holds it (standard FMI), whose force then comes from
      its start-of-step state, the iteration converges each step but the run is unstable on the
      stiff contact loop (negative damping of order k_H h, docs/vehicles.md);
    * loop-solve needs every contact force to depend directly on its rail input (ModelStructure)
      and the standard semantics;
    * without either, ``explicit = true`` in the map accepts a loop solve that degenerates to one
      exchange per step (first order, stable only for weak loops: warned)."""
    sample = vmap.input_semantics == "sample"
    u = fi.variables[rail_names(vmap.n_contacts)[0]].theirs
    if iterate:
        if not fi.state_save:
            alt = "use --coupling loop-solve" if fi.feedthrough else "it has no direct feedthrough either " \
                  f"({fi.no_feedthrough}); explicit = true in [vehicle_fmu_map] accepts a first-order explicit coupling"
            raise InterfaceError(f"{fi.label} has no state save (canGetAndSetFMUstate): {alt}")
        if sample:
            alt = "use --coupling loop-solve" if fi.feedthrough else \
                'declare input_semantics = "step-end" in [vehicle_fmu_map] if it takes the input as its step-end value'
            raise InterfaceError(
                f"{fi.label} holds its input `{u}` over each step (standard FMI, input_semantics = \"sample\"), so its "
                f"force comes from its start-of-step state; iterating steps with rollback is unstable on this loop: "
                f"{alt}")
        return False
    if not sample:
        raise InterfaceError(f'{fi.label} takes its input `{u}` as the step-end value (input_semantics = "step-end"), '
                             "which a loop solve at the communication point cannot give: use --coupling iterate")
    if fi.feedthrough:
        return False
    if vmap.explicit:
        return True
    if fi.state_save:
        raise InterfaceError(
            f'{fi.label}: {fi.no_feedthrough}, which coupling = "loop-solve" needs; coupling = "iterate" needs '
            'input_semantics = "step-end" (an FMU that takes its input as the step-end value); explicit = true in '
            "[vehicle_fmu_map] accepts a first-order explicit coupling (warned)")
    raise InterfaceError(
        f"{fi.label}: {fi.no_feedthrough} and it has no state save (canGetAndSetFMUstate): neither loop-solve nor "
        "iterate can couple it; explicit = true in [vehicle_fmu_map] accepts a first-order explicit coupling "
        "(warned; stable only for a weak loop)")
