"""SSP of a scenario whose vehicle is another tool's FMU (``vehicle_fmu``, docs/vehicles.md).

Export: the vehicle component is their FMU, byte for byte (``resources/Vehicle.fmu``), with
their start values (``[vehicle_fmu_parameters]``) as its parameter binding; each connection
between their variables and Track.fmu's carries the sign and unit conversion of the map as an
``ssc:LinearTransformation`` (end = factor x start + offset), so a host that only copies values
(libcosim) couples them right; the wheelrail annotation keeps the map, ``vehicle_fmu_P0`` and
the FMU's file name.

Load: a vehicle component that is not wheelrail's Vehicle.fmu (no wheelrail build record) is a
vehicle FMU: it is written to the FMU cache under the digest of its bytes and named by
``vehicle_fmu``; the names and signs of P and u_rail come from the connections (factor and
offset checked against the declared units), the rest of the map from the annotation.
"""
from __future__ import annotations

import functools
import hashlib
import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping

from ...atomic import atomic_write_bytes
from ...cosim.interface import FORCE, RAIL, base_name, force_names, rail_names
from ...errors import ScenarioError
from ...model.build_record import BuildRecord, model_description_root
from ...model.fmu_parameters import TRACK, VEHICLE
from ...model.fmu_variables import CONTACT_QUANTITIES
from ...model.scenario import Scenario
from ...model.vehicle_fmu import MAP_KEY, PARAMETERS_KEY

#: Scenario keys a vehicle FMU's SSP carries elsewhere than in the annotation (its binding, the FMU).
CARRIED = (PARAMETERS_KEY,)
#: Relative tolerance of a connection factor against the declared units' (a hand-written SSD's
#: decimal factors, e.g. 0.001 for 1/1000).
FACTOR_RTOL = 1e-12


def model_description(fmu: str | Path) -> Any:
    """fmpy's ModelDescription of the FMU file ``fmu``, parsed once per file version (an
    export reads it for the interface, the units and the connections)."""
    stat = os.stat(fmu)
    return _parsed(str(Path(fmu).resolve()), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _parsed(path: str, mtime_ns: int, size: int) -> Any:
    from fmpy import read_model_description

    return read_model_description(path)


def _interface(scenario: Scenario) -> Any:
    """The checked interface of the scenario's vehicle FMU (host.interface)."""
    from ...host.interface import check_vehicle_fmu_interface

    path = Path(scenario.vehicle.vehicle_fmu)
    return check_vehicle_fmu_interface(model_description(path), path.name, scenario.vehicle.fmu_spec,
                                       scenario.vehicle.vehicle_fmu_parameters)


def links(scenario: Scenario) -> list[tuple[str, str, str, str, float, float]]:
    """(start, connector, end, connector, factor, offset) of every connection: their force to
    Track's P (P = scale F + shift) and Track's u_rail to their input (theirs = (u - shift) / scale)."""
    fi = _interface(scenario)
    out = []
    for P, u in zip(force_names(scenario.n_contacts), rail_names(scenario.n_contacts)):  # the same names on both sides
        force, rail = fi.variables[P], fi.variables[u]
        out.append((VEHICLE, force.theirs, TRACK, P, force.scale, force.shift))
        out.append((TRACK, u, VEHICLE, rail.theirs, 1.0 / rail.scale, -rail.shift / rail.scale))
    return out


def add_transformation(connection: ET.Element, factor: float, offset: float, ssc: str) -> None:
    """A linear transformation inside ``connection`` unless it is the identity."""
    if factor != 1.0 or offset != 0.0:
        ET.SubElement(connection, f"{{{ssc}}}LinearTransformation", factor=repr(factor), offset=repr(offset + 0.0))


def unit_factors(scenario: Scenario) -> dict[str, dict[str, str]]:
    """factor and offset of their FMU's units that have them (for the SSD's unit definitions)."""
    md = model_description(scenario.vehicle.vehicle_fmu)
    out = {}
    for unit in md.unitDefinitions:
        b = unit.baseUnit
        if b is not None and (b.factor != 1.0 or b.offset != 0.0):
            out[unit.name] = {"factor": repr(float(b.factor)), "offset": repr(float(b.offset))}
    return out


def annotation_extras(scenario: Scenario, extras: dict[str, Any]) -> dict[str, Any]:
    """The annotation's keys for a vehicle FMU: its file name instead of its path, and not the
    start values (the component's binding holds them)."""
    out = {k: v for k, v in extras.items() if k not in CARRIED}
    out["vehicle_fmu"] = Path(scenario.vehicle.vehicle_fmu).name
    return out


# -- load ----------------------------------------------------------------------------------------
def is_vehicle_fmu(fmu: bytes) -> bool:
    """Whether the FMU ``fmu`` is another tool's, not wheelrail's Vehicle.fmu: it has no wheelrail
    build record, and is not a wheelrail Vehicle.fmu of a version before the records (model
    identifier "Vehicle" with the parameter ``input_mode``)."""
    root = model_description_root(fmu, "the SSP's vehicle FMU")
    if BuildRecord.from_model_description(root) is not None:
        return False
    cs = root.find("CoSimulation")
    names = {sv.get("name") for sv in root.iter("ScalarVariable")}
    return not (cs is not None and cs.get("modelIdentifier") == VEHICLE and "input_mode" in names)


def store(fmu: bytes, name: str) -> Path:
    """``fmu`` written once into the FMU cache under the digest of its bytes, as ``name``."""
    from ...host.cache import default_fmu_cache

    name = re.sub(r"[^A-Za-z0-9._-]", "_", Path(name).name) or "Vehicle.fmu"
    name = name if name.endswith(".fmu") else f"{name}.fmu"
    folder = default_fmu_cache() / f"vehicle-fmu-{hashlib.sha256(fmu).hexdigest()[:16]}"
    path = folder / name
    if not path.is_file():
        atomic_write_bytes(path, fmu)
    return path


def _transformation(conn: ET.Element, ssc: str, what: str) -> tuple[float, float]:
    children = list(conn)
    if not children:
        return 1.0, 0.0
    node = children[0]
    if len(children) > 1 or node.tag != f"{{{ssc}}}LinearTransformation":
        raise ScenarioError(f"SSP connection {what}: only one ssc:LinearTransformation is supported")
    try:
        return float(node.get("factor", 1.0)), float(node.get("offset", 0.0))
    except ValueError:
        raise ScenarioError(f"SSP connection {what}: factor and offset must be numbers") from None


def vehicle_fmu_keys(
    system: ET.Element, names: Mapping[str, str], fmu: bytes, values: Mapping[str, Any],
    annotation: Mapping[str, Any], ssd: str, ssc: str, n_contacts: int,
) -> dict[str, Any]:
    """The vehicle FMU's scenario keys of an SSP: ``names`` maps component names to TRACK or
    VEHICLE; ``values`` are the vehicle component's parameter values; ``n_contacts`` the track's."""
    from ...host.interface import unit_conversion

    found: dict[tuple[str, str], tuple[str, float, float]] = {}
    for conn in system.iter(f"{{{ssd}}}Connection"):
        start, end = names.get(conn.get("startElement")), names.get(conn.get("endElement"))
        what = (f"{conn.get('startElement')}.{conn.get('startConnector')} -> "
                f"{conn.get('endElement')}.{conn.get('endConnector')}")
        if {start, end} != {TRACK, VEHICLE}:
            raise ScenarioError(f"SSP connection {what} does not join the track and the vehicle")
        track_end = conn.get("endConnector") if end == TRACK else conn.get("startConnector")
        theirs = conn.get("startConnector") if end == TRACK else conn.get("endConnector")
        if (end, track_end) in found:
            raise ScenarioError(f"SSP connection {what}: a second connection to {track_end}")
        found[(end, track_end)] = (theirs, *_transformation(conn, ssc, what))
    stored = store(fmu, str(annotation.get("vehicle_fmu") or "Vehicle.fmu"))
    md = model_description(stored)
    variables = {v.name: v for v in md.modelVariables}
    vmap = dict(annotation.get(MAP_KEY) or {})
    forces, rails = [], []
    (si_P, _), (si_u, _) = CONTACT_QUANTITIES[FORCE], CONTACT_QUANTITIES[RAIL]
    for track_P, track_u in zip(force_names(n_contacts), rail_names(n_contacts)):
        for role, track_var, si, bucket in ((TRACK, track_P, si_P, forces), (VEHICLE, track_u, si_u, rails)):
            if (role, track_var) not in found:
                raise ScenarioError(f"the SSP does not connect the vehicle FMU to Track.{track_var}")
            theirs, factor, offset = found[(role, track_var)]
            var = variables.get(theirs)
            if var is None:
                raise ScenarioError(f"SSP: {stored.name} has no variable `{theirs}` (connected to Track.{track_var})")
            unit, shift = unit_conversion(md, stored.name, var, f"connected to Track.{track_var}", si)
            if role == VEHICLE:  # Track.u_rail -> theirs: the inverse of ours = sign (unit theirs + shift)
                factor, offset = 1.0 / factor if factor else math.inf, -offset / factor if factor else math.inf
            sign = factor / unit if unit else math.nan
            if not (math.isclose(abs(sign), 1.0, rel_tol=FACTOR_RTOL)
                    and math.isclose(offset, sign * shift, rel_tol=FACTOR_RTOL, abs_tol=1e-300)):
                raise ScenarioError(f"SSP connection of `{theirs}` to Track.{track_var}: the transformation "
                                    f"(factor {factor:g}, offset {offset:g}) is not a sign flip of its unit "
                                    f"{var.unit!r}")
            bucket.append({"name": theirs, "sign": 1 if sign > 0 else -1})
    for key in list(vmap):
        if base_name(key) in (FORCE, RAIL):
            del vmap[key]
    vmap.update({FORCE: forces if n_contacts > 1 else forces[0], RAIL: rails if n_contacts > 1 else rails[0]})
    return {"vehicle_fmu": str(stored), MAP_KEY: vmap, PARAMETERS_KEY: dict(values)}
