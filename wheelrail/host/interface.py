"""Checks before a run: does each FMU fit the coupling and the scenario?

:func:`check_track_interface` and :func:`check_vehicle_interface` refuse an FMU whose
coupling variables do not fit (missing, wrong causality or type, missing or wrong unit),
that lacks a parameter the scenario sets, or that cannot save its state when the step
iteration needs it.  :func:`check_build` refuses a wheelrail FMU built for another vehicle
(its build record, :mod:`wheelrail.model.build_record`).  Each raises a one-line
:class:`~wheelrail.errors.InterfaceError` naming the FMU file and the variable.
"""
from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import InterfaceError
from ..model.build_record import BuildRecord

log = logging.getLogger(__name__)

#: Coupling variables of one contact: name -> (causality, unit).
TRACK_INTERFACE = {"P": ("input", "N"), "w0": ("output", "m"), "z": ("output", "m"), "u_rail": ("output", "m")}
VEHICLE_INTERFACE = {"u_rail": ("input", "m"), "P": ("output", "N")}


def _per_contact(interface: Mapping[str, tuple[str, str]], n_contacts: int) -> dict[str, tuple[str, str]]:
    """The coupling variables of ``n_contacts``: the names as they are for one, FMI arrays
    name[1..n] for several."""
    if n_contacts == 1:
        return dict(interface)
    return {f"{name}[{i}]": kind for name, kind in interface.items() for i in range(1, n_contacts + 1)}


def _check_interface(
    md: Any, role: str, required: Mapping[str, tuple[str, str]], needs_state: bool, parameters: Iterable[str]
) -> None:
    label = f"{role} FMU {md.modelName!r}"
    variables = {v.name: v for v in md.modelVariables}
    for name, (causality, unit) in required.items():
        var = variables.get(name)
        if var is None:
            raise InterfaceError(f"{label} has no {causality} `{name}` [{unit}], which the coupling needs")
        if var.causality != causality:
            raise InterfaceError(f"{label}: `{name}` must be an {causality}, is {var.causality}")
        if var.type != "Real":
            raise InterfaceError(f"{label}: `{name}` must be Real, is {var.type}")
        if var.unit is None:
            raise InterfaceError(f"{label}: `{name}` has no unit; the coupling needs {unit!r}")
        if var.unit != unit:
            raise InterfaceError(f"{label}: `{name}` has unit {var.unit!r}; the coupling needs {unit!r}")
    for name in parameters:
        var = variables.get(name)
        if var is None or var.causality != "parameter":
            raise InterfaceError(f"{label} has no parameter `{name}`, which the scenario sets")
    if needs_state and not (md.coSimulation and md.coSimulation.canGetAndSetFMUstate):
        raise InterfaceError(f'{label} cannot get and set its state, which coupling = "iterate" needs')


def check_track_interface(
    model_description: Any, needs_state: bool = False, parameters: Iterable[str] = (), n_contacts: int = 1,
) -> None:
    """Refuse a track FMU without input P [N] and outputs w0, z, u_rail [m] (each per contact
    for several; fmpy's ModelDescription), without ``parameters``, or without state
    save/restore if needed."""
    _check_interface(model_description, "track", _per_contact(TRACK_INTERFACE, n_contacts), needs_state, parameters)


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
    required = _per_contact(VEHICLE_INTERFACE, n_contacts)
    required.update({f"w[{i}]": ("output", "m") for i in range(1, (n_dofs or 0) + 1)})
    _check_interface(model_description, "vehicle", required, needs_state, parameters)


def read_build_record(fmu: str | Path) -> BuildRecord | None:
    """The build record in an FMU's modelDescription.xml (None: not built by wheelrail)."""
    path = Path(fmu)
    try:
        with zipfile.ZipFile(path) as archive:
            root = ET.fromstring(archive.read("modelDescription.xml"))
    except zipfile.BadZipFile:
        raise InterfaceError(f"{path.name} is not an FMU (not a zip archive)") from None
    except KeyError:
        raise InterfaceError(f"{path.name} is not an FMU (no modelDescription.xml)") from None
    except ET.ParseError as exc:
        raise InterfaceError(f"{path.name}: invalid modelDescription.xml: {exc}") from None
    return BuildRecord.from_model_description(root)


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
        log.warning("%s was built from other wheelrail sources (%s, this installation: %s)", path, record.source, source)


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
    """The wheels' offsets a_i [m] a vehicle FMU declares (calculated parameters a[2..n];
    one wheel at 0 without them)."""
    found = {v.name: v for v in model_description.modelVariables if v.name.startswith("a[")}
    n = 1 + len(found)
    return (0.0, *(float(found[f"a[{i}]"].start) for i in range(2, n + 1)))
