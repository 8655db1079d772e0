"""The SSP 1.0 vocabulary wheelrail uses, and what it reads of an FMU's modelDescription.xml.

Shared by the export (:mod:`wheelrail.io.ssp.export`) and the import (:mod:`wheelrail.io.ssp.load`).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...cosim.interface import FORCE, base_name, force_names, rail_names
from ...errors import ScenarioError
from ...model.build_record import model_description_root
from ...model.fmu_parameters import TRACK, VEHICLE

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
WHEELRAIL = "urn:wheelrail:scenario"
# libcosim's SSP parser matches the literal prefixes "ssd:", "ssc:", "ssv:" and "osp:"
for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP), ("wr", WHEELRAIL)):
    ET.register_namespace(_prefix, _uri)

SSD_NAME = "SystemStructure.ssd"
def connections(n_contacts: int = 1) -> tuple[tuple[str, str, str, str], ...]:
    """(start component, connector, end component, connector) of the loop wheelrail couples:
    Vehicle.P -> Track.P and Track.u_rail -> Vehicle.u_rail for each contact (the FMI array
    names P[i], u_rail[i] for several)."""
    return tuple(link for P, u in zip(force_names(n_contacts), rail_names(n_contacts))
                 for link in ((VEHICLE, P, TRACK, P), (TRACK, u, VEHICLE, u)))


def track_contacts(info: "FmuInfo") -> int:
    """How many contacts a Track FMU has: its inputs P (one) or P[1..n]."""
    n = sum(1 for v in info.variables.values()
            if v.causality == "input" and v.name != FORCE and base_name(v.name) == FORCE)
    return n or 1


#: Scenario keys carried by the SSP's experiment, not by the wheelrail annotation.
EXPERIMENT_KEYS = ("step", "tend")


def qname(ns: str, tag: str) -> str:
    """ElementTree's {namespace}tag."""
    return f"{{{ns}}}{tag}"


# -- the FMUs' model descriptions ---------------------------------------------------------
@dataclass(frozen=True)
class FmuVariable:
    name: str
    causality: str
    type: str  # "Real" | "Integer" | "Boolean" | "String"; FMI 3.0: its type's element name if SSP 1.0 has none
    start: Any
    unit: str | None
    dimensions: int = 0  # FMI 3.0 arrays: the number of <Dimension> elements (0: a scalar)


@dataclass(frozen=True)
class FmuInfo:
    """What the SSP code needs of an FMU's modelDescription.xml."""

    model_identifier: str
    variables: dict[str, FmuVariable]
    units: dict[str, dict[str, int]] = field(default_factory=dict)  # name -> SI exponents


#: FMI 3.0 variable types that SSP 1.0's connector types (ssc:Real, ssc:Integer, ssc:Boolean,
#: ssc:String) express; any other (Float32, the other integer widths, Binary, Clock) keeps its
#: FMI 3 name, which an SSP 1.0 connector cannot carry.
SSP_TYPE_OF_FMI3 = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
SSP1_TYPES = ("Real", "Integer", "Boolean", "String")


def read_fmu_info(fmu: bytes | str | Path, what: str = "the FMU") -> FmuInfo:
    """Parse the modelDescription.xml of an FMU, FMI 2.0 or 3.0 (a path or the FMU's bytes);
    ScenarioError naming ``what`` if it is no FMU."""
    root = model_description_root(fmu, what)
    cs = root.find("CoSimulation")
    if cs is None:
        raise ScenarioError(f"{what} has no CoSimulation interface")
    fmi3 = root.get("fmiVersion", "").startswith("3")
    variables = {}
    for sv in root.find("ModelVariables") if fmi3 else root.iter("ScalarVariable"):
        kind = sv if fmi3 else next(iter(sv))
        tag = SSP_TYPE_OF_FMI3.get(kind.tag, kind.tag) if fmi3 else kind.tag
        start = kind.get("start")
        if start is not None and tag in ("Real", "Integer") and " " not in start:
            start = float(start) if tag == "Real" else int(start)
        elif start is not None and tag == "Boolean":
            start = start == "true"
        variables[sv.get("name")] = FmuVariable(
            sv.get("name"), sv.get("causality", "local"), tag, start, kind.get("unit"),
            len(kind.findall("Dimension")) if fmi3 else 0,
        )
    units = {}
    for unit in root.iter("Unit"):
        base = unit.find("BaseUnit")
        units[unit.get("name")] = {k: int(v) for k, v in (base.attrib if base is not None else {}).items()
                                   if k not in ("factor", "offset")}
    return FmuInfo(cs.get("modelIdentifier"), variables, units)
