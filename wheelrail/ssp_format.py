"""The SSP 1.0 vocabulary wheelrail uses, and what it reads of an FMU's modelDescription.xml.

Shared by the export and the import in :mod:`wheelrail.ssp`.
"""
from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
WHEELRAIL = "urn:wheelrail:scenario"
# libcosim's SSP parser matches the literal prefixes "ssd:", "ssc:", "ssv:" and "osp:"
for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP), ("wr", WHEELRAIL)):
    ET.register_namespace(_prefix, _uri)

SSD_NAME = "SystemStructure.ssd"
TRACK, VEHICLE = "Track", "Vehicle"  # component names and FMU model identifiers
#: (start component, connector, end component, connector): the loop wheelrail couples.
CONNECTIONS = ((VEHICLE, "P", TRACK, "P"), (TRACK, "u_rail", VEHICLE, "u_rail"))
#: FMU parameters whose scenario key has another name.
RENAMED = {"hold": "track_hold"}
CHAIN = re.compile(r"^(m|k|c)\[(\d+)\]$")
CHAIN_KEY = {"m": "m", "k": "k", "c": "c_vehicle"}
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
    type: str  # "Real" | "Integer" | "Boolean" | "String"
    start: Any
    unit: str | None


@dataclass(frozen=True)
class FmuInfo:
    """What the SSP code needs of an FMU's modelDescription.xml."""

    model_identifier: str
    variables: dict[str, FmuVariable]
    units: dict[str, dict[str, int]] = field(default_factory=dict)  # name -> SI exponents

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality == causality]


def read_fmu_info(fmu: bytes | str | Path) -> FmuInfo:
    """Parse the modelDescription.xml of an FMU (a path or the FMU's bytes)."""
    source = io.BytesIO(fmu) if isinstance(fmu, bytes) else fmu
    with zipfile.ZipFile(source) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError("the FMU has no CoSimulation interface")
    variables = {}
    for sv in root.iter("ScalarVariable"):
        kind = next(iter(sv))
        start = kind.get("start")
        if start is not None and kind.tag in ("Real", "Integer"):
            start = float(start) if kind.tag == "Real" else int(start)
        elif start is not None and kind.tag == "Boolean":
            start = start == "true"
        variables[sv.get("name")] = FmuVariable(
            sv.get("name"), sv.get("causality", "local"), kind.tag, start, kind.get("unit")
        )
    units = {}
    for unit in root.iter("Unit"):
        base = unit.find("BaseUnit")
        units[unit.get("name")] = {k: int(v) for k, v in (base.attrib if base is not None else {}).items()
                                   if k not in ("factor", "offset")}
    return FmuInfo(cs.get("modelIdentifier"), variables, units)


def scenario_key(fmu_name: str) -> str:
    """The scenario key (m, k, c_vehicle for the chain's m[i], k[i], c[i]) of an FMU parameter."""
    match = CHAIN.match(fmu_name)
    if match:
        return CHAIN_KEY[match.group(1)]
    return RENAMED.get(fmu_name, fmu_name)
