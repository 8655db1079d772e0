"""Reading an SSP 1.0 system of wheelrail's Track and Vehicle FMUs back into a scenario.

:func:`load_ssp` reads any SSP (``.ssp`` archive, ``.ssd`` file or an unpacked folder)
whose system holds these two FMUs so connected, with parameters inline or in ``.ssv``
files, and maps the parameter values back to a :class:`~wheelrail.model.scenario.Scenario`
(:func:`wheelrail.model.fmu_parameters.track_keys` / ``vehicle_keys``): unset parameters
take the FMU's start values.  ``wheelrail run FILE.ssp`` runs that scenario with wheelrail's
master on wheelrail's own FMUs.  Anything that cannot be mapped raises a one-line
:class:`~wheelrail.errors.ScenarioError` naming it.
"""
from __future__ import annotations

import json
import os
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any, Mapping

from ...errors import ScenarioError
from ...model.fmu_parameters import TRACK, VEHICLE, track_keys, vehicle_keys
from ...model.scenario import FIELD_NAMES, Scenario
from ..scenario_files import from_dict
from .format import OSP, SSC, SSD, SSD_NAME, SSV, WHEELRAIL, FmuInfo, connections, read_fmu_info, track_contacts
from .format import qname as _q
from . import foreign


class _Files:
    """The files of an SSP: a zip archive (.ssp), a folder holding SystemStructure.ssd, or
    an .ssd file; names are relative to the .ssd's folder."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._zip: zipfile.ZipFile | None = None
        if not self.path.exists():
            raise ScenarioError(f"SSP file {str(path)!r} does not exist")
        if self.path.is_dir():
            self._folder, self.ssd_name = self.path, SSD_NAME
        elif zipfile.is_zipfile(self.path):
            self._zip, self._folder, self.ssd_name = zipfile.ZipFile(self.path), None, SSD_NAME
        elif self.path.suffix == ".ssp":
            raise ScenarioError(f"SSP file {self.path.name} is not an SSP archive (not a zip file)")
        else:
            self._folder, self.ssd_name = self.path.parent, self.path.name

    def __enter__(self) -> "_Files":
        return self

    def __exit__(self, *exc: object) -> None:
        if self._zip is not None:
            self._zip.close()

    def read(self, name: str, what: str) -> bytes:
        """The bytes of ``name`` (relative, or a file: URI / absolute path); ``what`` names
        the referrer in the error message."""
        if name.startswith("file:"):
            name = re.sub(r"^file:(//)?", "", name)
        if os.path.isabs(name):
            target = Path(name)
        elif self._zip is not None:
            member = str(PurePosixPath(os.path.normpath(name)))
            try:
                return self._zip.read(member)
            except KeyError:
                raise ScenarioError(f"{what}: {name!r} is not in {self.path.name}") from None
        else:
            target = self._folder / name
        if not target.is_file():
            raise ScenarioError(f"{what}: {name!r} does not exist")
        return target.read_bytes()


@dataclass
class _Component:
    name: str
    info: FmuInfo
    connectors: dict[str, str]  # name -> kind
    values: dict[str, Any]  # parameter values set by the SSP
    fmu: bytes = b""  # another tool's vehicle FMU (wheelrail.io.ssp.foreign): its bytes


def _parameter_set(node: ET.Element, what: str) -> dict[str, Any]:
    if node is None or node.tag != _q(SSV, "ParameterSet"):
        raise ScenarioError(f"{what}: expected an ssv:ParameterSet")
    values: dict[str, Any] = {}
    for param in node.iter(_q(SSV, "Parameter")):
        kind = next((c for c in param if c.tag.startswith(f"{{{SSV}}}")), None)
        if kind is None or kind.get("value") is None:
            raise ScenarioError(f"{what}: parameter {param.get('name')!r} has no value")
        tag, text = kind.tag.split("}")[1], kind.get("value")
        converters = {"Real": float, "Integer": int, "String": str, "Boolean": lambda v: v in ("true", "1")}
        if tag not in converters:
            raise ScenarioError(f"{what}: parameter {param.get('name')!r} has unsupported type ssv:{tag}")
        try:
            values[param.get("name")] = converters[tag](text)
        except ValueError:
            raise ScenarioError(f"{what}: parameter {param.get('name')!r} = {text!r} "
                                f"is not a valid ssv:{tag}") from None
    return values


def _bindings(comp: ET.Element, files: _Files, what: str) -> dict[str, Any]:
    nodes = comp.findall(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding")
    if len(nodes) > 1:
        raise ScenarioError(f"{what}: more than one ssd:ParameterBinding is not supported "
                         "(libcosim applies only the first)")
    if not nodes:
        return {}
    binding = nodes[0]
    if binding.get("source"):
        node = ET.fromstring(files.read(binding.get("source"), what))
    else:
        node = binding.find(f"{{{SSD}}}ParameterValues/{{{SSV}}}ParameterSet")
    values = _parameter_set(node, what)
    prefix = binding.get("prefix", "")
    return {k[len(prefix):] if prefix and k.startswith(prefix) else k: v for k, v in values.items()}


def _components(system: ET.Element, files: _Files, vehicle_fmu: bool = False) -> dict[str, _Component]:
    """Track and Vehicle, identified by the model identifier of each component's FMU (the
    vehicle: another tool's FMU if ``vehicle_fmu`` says so or it is not wheelrail's)."""
    found: dict[str, _Component] = {}
    elements = system.find(_q(SSD, "Elements"))
    for comp in [] if elements is None else list(elements):
        name = comp.get("name")
        what = f"SSP component {name!r}"
        if comp.tag != _q(SSD, "Component"):
            raise ScenarioError(f"{what}: only FMU components are supported, not {comp.tag.split('}')[-1]}")
        data = files.read(comp.get("source", ""), what)
        info = read_fmu_info(data, f"{what}'s FMU {comp.get('source')!r}")
        if info.model_identifier != TRACK and (vehicle_fmu or foreign.is_vehicle_fmu(data)):
            if VEHICLE in found:
                raise ScenarioError(f"{what}: a second vehicle FMU")
            connectors = {c.get("name"): c.get("kind") for c in comp.iter(_q(SSD, "Connector"))}
            found[VEHICLE] = _Component(name, info, connectors, _bindings(comp, files, what), data)
            continue
        if info.model_identifier not in (TRACK, VEHICLE):
            raise ScenarioError(f"{what}: {info.model_identifier!r} is neither wheelrail's Track nor Vehicle FMU")
        if info.model_identifier in found:
            raise ScenarioError(f"{what}: a second {info.model_identifier} FMU")
        connectors = {c.get("name"): c.get("kind") for c in comp.iter(_q(SSD, "Connector"))}
        found[info.model_identifier] = _Component(name, info, connectors, _bindings(comp, files, what))
    missing = [m for m in (TRACK, VEHICLE) if m not in found]
    if missing:
        raise ScenarioError(f"the SSP has no {' and no '.join(missing)} FMU component")
    return found


def _check_connections(system: ET.Element, comps: Mapping[str, _Component]) -> None:
    if comps[VEHICLE].fmu:
        return  # another tool's vehicle FMU: its connections are read by foreign.vehicle_fmu_keys
    names = {c.name: model for model, c in comps.items()}
    links = connections(track_contacts(comps[TRACK].info))
    seen = set()
    for conn in system.iter(_q(SSD, "Connection")):
        start, end = names.get(conn.get("startElement")), names.get(conn.get("endElement"))
        link = (start, conn.get("startConnector"), end, conn.get("endConnector"))
        if link not in links:
            raise ScenarioError(f"SSP connection {conn.get('startElement')}.{conn.get('startConnector')} -> "
                             f"{conn.get('endElement')}.{conn.get('endConnector')} is not one wheelrail couples "
                             "(Vehicle.P -> Track.P, Track.u_rail -> Vehicle.u_rail; P[i], u_rail[i] for "
                             "several contacts)")
        if len(conn):
            raise ScenarioError(f"SSP connection {link}: transformations are not supported")
        seen.add(link)
    for link in links:
        if link not in seen:
            raise ScenarioError(f"the SSP does not connect {link[0]}.{link[1]} -> {link[2]}.{link[3]}")


def _effective(comp: _Component) -> dict[str, Any]:
    """Every parameter value the FMU would run with: its start values, then the SSP's."""
    for name in comp.values:
        var = comp.info.variables.get(name)
        if var is None:
            raise ScenarioError(f"SSP component {comp.name!r}: the FMU has no variable `{name}`")
        if var.causality != "parameter":
            raise ScenarioError(f"SSP component {comp.name!r}: `{name}` is an {var.causality}, "
                             "not a parameter; wheelrail's master sets the coupling inputs")
    values = {n: v.start for n, v in comp.info.variables.items() if v.causality == "parameter"}
    values.update(comp.values)
    return values


def _experiment(root: ET.Element) -> dict[str, float]:
    node = root.find(_q(SSD, "DefaultExperiment"))
    data: dict[str, float] = {}
    if node is None:
        return data
    if float(node.get("startTime", 0.0)) != 0.0:
        raise ScenarioError(f"SSP DefaultExperiment startTime = {node.get('startTime')}: the wheel starts at "
                         "x = 0 at t = 0, so it must be 0")
    if node.get("stopTime") is not None:
        data["tend"] = float(node.get("stopTime"))
    algorithm = node.find(f".//{{{OSP}}}FixedStepAlgorithm")
    if algorithm is not None and algorithm.get("baseStepSize") is not None:
        data["step"] = float(algorithm.get("baseStepSize"))
    return data


def _annotation(root: ET.Element) -> dict[str, Any]:
    """The scenario keys of the wheelrail annotation (JSON values), if there is one."""
    fields = set(FIELD_NAMES)
    data: dict[str, Any] = {}
    for ann in root.findall(f"{{{SSD}}}Annotations/{{{SSC}}}Annotation"):
        if ann.get("type") != WHEELRAIL:
            continue
        for key in ann.iter(_q(WHEELRAIL, "Key")):
            name = key.get("name")
            if name not in fields:
                raise ScenarioError(f"SSP wheelrail annotation: unknown scenario key `{name}`")
            try:
                data[name] = json.loads(key.get("value", ""))
            except json.JSONDecodeError:
                raise ScenarioError(f"SSP wheelrail annotation: key `{name}` has no JSON value: "
                                 f"{key.get('value')!r}") from None
    return data


def _fmu_keys(comps: Mapping[str, "_Component"], data: dict[str, Any]) -> None:
    """The scenario keys the two FMUs' parameter values carry, merged into ``data``."""
    track = track_keys(_effective(comps[TRACK]))
    effective = _effective(comps[VEHICLE])  # checks the SSP's values are parameters
    vehicle = vehicle_keys(effective) if not comps[VEHICLE].fmu else {}  # a vehicle FMU's: foreign.py
    track_initial = track.pop("initial", "rest")
    if track["irregularity"] == "none" and data.get("irregularity") == "corrugation":
        track["irregularity"], track["e"] = "corrugation", 0.0  # a corrugation of depth 0
    data.update(track)
    data.update(vehicle)
    if data.get("track_model") == "dynamic" and track_initial != data.get("initial") and not comps[VEHICLE].fmu:
        raise ScenarioError(f"SSP: Track `initial` = {track_initial!r} and Vehicle `initial` = "
                            f"{data.get('initial')!r} differ; a wheelrail scenario has one `initial`")


def load_ssp(path: str | Path) -> Scenario:
    """The scenario of an SSP holding wheelrail's Track and Vehicle FMUs (see the module
    docstring).  Raises ValueError naming what does not fit."""
    with _Files(path) as files:
        try:
            root = ET.fromstring(files.read(files.ssd_name, "SSP"))
        except ET.ParseError as exc:
            raise ScenarioError(f"SSP {Path(path).name}: invalid XML in {files.ssd_name}: {exc}") from None
        if root.tag != _q(SSD, "SystemStructureDescription"):
            raise ScenarioError(f"SSP {Path(path).name}: {files.ssd_name} is not an SSP 1.0 SystemStructureDescription")
        system = root.find(_q(SSD, "System"))
        if system is None:
            raise ScenarioError(f"SSP {Path(path).name}: no ssd:System")
        try:
            comps = _components(system, files, bool(_annotation(root).get("vehicle_fmu")))
        except ScenarioError as exc:
            raise ScenarioError(f"SSP {Path(path).name}: {exc}", key=exc.key) from None
    _check_connections(system, comps)
    data: dict[str, Any] = {"name": root.get("name") or Path(path).stem}
    data.update(_annotation(root))
    data.update(_experiment(root))
    _fmu_keys(comps, data)
    if comps[VEHICLE].fmu:
        data.update(foreign.vehicle_fmu_keys(system, {c.name: m for m, c in comps.items()}, comps[VEHICLE].fmu,
                                             comps[VEHICLE].values, data, SSD, SSC, track_contacts(comps[TRACK].info)))
    try:
        return from_dict(data)
    except ScenarioError as exc:
        raise ScenarioError(f"SSP {Path(path).name}: {exc}", key=exc.key) from None
