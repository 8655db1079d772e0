"""SSP 1.0 (System Structure and Parameterization) archives of a scenario.

:func:`export_ssp` writes ``FILE.ssp``, a zip with

* ``SystemStructure.ssd``: the system with two components, ``Track`` and ``Vehicle``
  (``resources/Track.fmu``, ``resources/Vehicle.fmu``), their input/output connectors,
  the connections Vehicle.P -> Track.P and Track.u_rail -> Vehicle.u_rail, the scenario's
  FMU parameter values as inline ``ssd:ParameterValues`` (an ``ssv:ParameterSet``), and
  ``ssd:DefaultExperiment`` 0..tend with the Open Simulation Platform annotation
  ``osp:FixedStepAlgorithm baseStepSize = step`` (what libcosim reads);
* an annotation ``urn:wheelrail:scenario`` with the scenario keys that are not FMU
  parameters (name, coupling settings, ...; values as JSON), which other tools ignore;
* ``resources/``: the two FMUs.

The parameters are those :func:`wheelrail.fmu_backend.track_parameters` and
:func:`~wheelrail.fmu_backend.vehicle_parameters` give, with ``input_mode = "sample"``
(standard FMI semantics, what a host without a loop solver needs).

:func:`load_ssp` reads any SSP (``.ssp`` archive, ``.ssd`` file or an unpacked folder)
whose system holds these two FMUs so connected, with parameters inline or in ``.ssv``
files, and maps the parameter values back to a :class:`~wheelrail.scenario.Scenario`:
unset parameters take the FMU's start values, the Vehicle's ``m[i]``, ``k[i]``, ``c[i]``
become ``m``, ``k``, ``c_vehicle``, the Track's ``hold`` becomes ``track_hold``, ``e`` and
``profile_file`` give ``irregularity``.  ``wheelrail run FILE.ssp`` runs that scenario
with wheelrail's iterating master on wheelrail's own FMUs.  Anything that cannot be
mapped raises ``ValueError`` naming it.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any, Mapping

from cosim_component import InputMode

from .scenario import Scenario, from_dict
from .ssp_format import (
    CHAIN,
    CHAIN_KEY,
    CONNECTIONS,
    EXPERIMENT_KEYS,
    OSP,
    SSC,
    SSD,
    SSD_NAME,
    SSV,
    TRACK,
    VEHICLE,
    WHEELRAIL,
    FmuInfo,
    qname as _q,
    read_fmu_info,
    scenario_key as _scenario_key,
)

__all__ = ["export_ssp", "load_ssp", "system_structure", "read_fmu_info", "SSD_NAME"]


# -- export -------------------------------------------------------------------------------
def _ssp_parameters(scenario: Scenario) -> dict[str, dict[str, Any]]:
    from .fmu_backend import track_parameters, vehicle_parameters

    return {
        TRACK: track_parameters(scenario, InputMode.SAMPLE),
        VEHICLE: vehicle_parameters(scenario, InputMode.SAMPLE),
    }


def _scenario_extras(scenario: Scenario) -> dict[str, Any]:
    """Scenario keys that neither an FMU parameter nor the experiment carries."""
    carried = {_scenario_key(name) for values in _ssp_parameters(scenario).values() for name in values}
    carried |= {"e", "profile_file", *EXPERIMENT_KEYS}
    return {k: v for k, v in scenario.to_dict().items() if k not in carried}


def _value_element(parent: ET.Element, ns: str, value: Any) -> None:
    if isinstance(value, str):
        ET.SubElement(parent, _q(ns, "String"), value=value)
    elif isinstance(value, bool):
        ET.SubElement(parent, _q(ns, "Boolean"), value="true" if value else "false")
    elif isinstance(value, int):
        ET.SubElement(parent, _q(ns, "Integer"), value=str(value))
    else:
        ET.SubElement(parent, _q(ns, "Real"), value=repr(float(value)))


def _component(elements: ET.Element, name: str, info: FmuInfo, values: Mapping[str, Any]) -> set[str]:
    comp = ET.SubElement(elements, _q(SSD, "Component"), name=name,
                         type="application/x-fmu-sharedlibrary", source=f"resources/{name}.fmu")
    connectors = ET.SubElement(comp, _q(SSD, "Connectors"))
    used_units = set()
    for var in info.variables.values():
        if var.causality not in ("input", "output"):
            continue
        connector = ET.SubElement(connectors, _q(SSD, "Connector"), name=var.name, kind=var.causality)
        attrs = {"unit": var.unit} if var.unit else {}
        ET.SubElement(connector, _q(SSC, var.type), attrs)
        used_units |= {var.unit} if var.unit else set()
    missing = sorted(set(values) - set(info.variables))
    if missing:
        raise ValueError(f"{name}.fmu has no parameter {', '.join(missing)}")
    bindings = ET.SubElement(comp, _q(SSD, "ParameterBindings"))
    binding = ET.SubElement(bindings, _q(SSD, "ParameterBinding"))
    inline = ET.SubElement(binding, _q(SSD, "ParameterValues"))
    pset = ET.SubElement(inline, _q(SSV, "ParameterSet"), version="1.0", name=f"{name}-parameters")
    params = ET.SubElement(pset, _q(SSV, "Parameters"))
    for pname, value in values.items():
        _value_element(ET.SubElement(params, _q(SSV, "Parameter"), name=pname), SSV, value)
    return used_units


def system_structure(scenario: Scenario, infos: Mapping[str, FmuInfo]) -> bytes:
    """SystemStructure.ssd of ``scenario`` for the FMUs described by ``infos`` (by component)."""
    root = ET.Element(_q(SSD, "SystemStructureDescription"), version="1.0", name=scenario.name,
                      generationTool="wheelrail")
    system = ET.SubElement(root, _q(SSD, "System"), name=scenario.name,
                           description=scenario.description or scenario.name)
    elements = ET.SubElement(system, _q(SSD, "Elements"))
    used: set[str] = set()
    for name, values in _ssp_parameters(scenario).items():
        used |= _component(elements, name, infos[name], values)
    connections = ET.SubElement(system, _q(SSD, "Connections"))
    for start, start_conn, end, end_conn in CONNECTIONS:
        ET.SubElement(connections, _q(SSD, "Connection"), startElement=start, startConnector=start_conn,
                      endElement=end, endConnector=end_conn)
    if used:
        units = ET.SubElement(root, _q(SSD, "Units"))
        all_units = {k: v for info in infos.values() for k, v in info.units.items()}
        for name in sorted(used):
            unit = ET.SubElement(units, _q(SSC, "Unit"), name=name)
            ET.SubElement(unit, _q(SSC, "BaseUnit"), {k: str(e) for k, e in all_units.get(name, {}).items()})
    experiment = ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime="0.0", stopTime=repr(scenario.tend))
    osp = ET.SubElement(ET.SubElement(experiment, _q(SSD, "Annotations")), _q(SSC, "Annotation"),
                        type="com.opensimulationplatform")
    ET.SubElement(ET.SubElement(osp, _q(OSP, "Algorithm")), _q(OSP, "FixedStepAlgorithm"),
                  baseStepSize=repr(scenario.step))
    annotation = ET.SubElement(ET.SubElement(root, _q(SSD, "Annotations")), _q(SSC, "Annotation"),
                               type=WHEELRAIL)
    keys = ET.SubElement(annotation, _q(WHEELRAIL, "Scenario"))
    for key, value in _scenario_extras(scenario).items():  # values as JSON: types survive
        ET.SubElement(keys, _q(WHEELRAIL, "Key"), name=key, value=json.dumps(value))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(scenario: Scenario, out_path: str | Path, fmu_dir: str | Path | None = None) -> Path:
    """Write the SSP 1.0 archive of ``scenario`` to ``out_path`` (atomically) and return it.
    The FMUs come from ``fmu_dir`` or wheelrail's FMU cache (built if needed)."""
    from .fmu_backend import ensure_fmus

    fmus = dict(zip((TRACK, VEHICLE), ensure_fmus(scenario.n_masses, fmu_dir)))
    infos = {name: read_fmu_info(path) for name, path in fmus.items()}
    ssd = system_structure(scenario, infos)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(SSD_NAME, ssd)
            for name, path in fmus.items():
                archive.write(path, f"resources/{name}.fmu")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


# -- import -------------------------------------------------------------------------------
class _Files:
    """The files of an SSP: a zip archive (.ssp), a folder holding SystemStructure.ssd, or
    an .ssd file; names are relative to the .ssd's folder."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._zip: zipfile.ZipFile | None = None
        if not self.path.exists():
            raise ValueError(f"SSP file {str(path)!r} does not exist")
        if self.path.is_dir():
            self._folder, self.ssd_name = self.path, SSD_NAME
        elif zipfile.is_zipfile(self.path):
            self._zip, self._folder, self.ssd_name = zipfile.ZipFile(self.path), None, SSD_NAME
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
                raise ValueError(f"{what}: {name!r} is not in {self.path.name}") from None
        else:
            target = self._folder / name
        if not target.is_file():
            raise ValueError(f"{what}: {name!r} does not exist")
        return target.read_bytes()


@dataclass
class _Component:
    name: str
    info: FmuInfo
    connectors: dict[str, str]  # name -> kind
    values: dict[str, Any]  # parameter values set by the SSP


def _parameter_set(node: ET.Element, what: str) -> dict[str, Any]:
    if node is None or node.tag != _q(SSV, "ParameterSet"):
        raise ValueError(f"{what}: expected an ssv:ParameterSet")
    values: dict[str, Any] = {}
    for param in node.iter(_q(SSV, "Parameter")):
        kind = next((c for c in param if c.tag.startswith(f"{{{SSV}}}")), None)
        if kind is None or kind.get("value") is None:
            raise ValueError(f"{what}: parameter {param.get('name')!r} has no value")
        tag, text = kind.tag.split("}")[1], kind.get("value")
        converters = {"Real": float, "Integer": int, "String": str, "Boolean": lambda v: v in ("true", "1")}
        if tag not in converters:
            raise ValueError(f"{what}: parameter {param.get('name')!r} has unsupported type ssv:{tag}")
        values[param.get("name")] = converters[tag](text)
    return values


def _bindings(comp: ET.Element, files: _Files, what: str) -> dict[str, Any]:
    nodes = comp.findall(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding")
    if len(nodes) > 1:
        raise ValueError(f"{what}: more than one ssd:ParameterBinding is not supported "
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


def _components(system: ET.Element, files: _Files) -> dict[str, _Component]:
    """Track and Vehicle, identified by the model identifier of each component's FMU."""
    found: dict[str, _Component] = {}
    elements = system.find(_q(SSD, "Elements"))
    for comp in [] if elements is None else list(elements):
        name = comp.get("name")
        what = f"SSP component {name!r}"
        if comp.tag != _q(SSD, "Component"):
            raise ValueError(f"{what}: only FMU components are supported, not {comp.tag.split('}')[-1]}")
        info = read_fmu_info(files.read(comp.get("source", ""), what))
        if info.model_identifier not in (TRACK, VEHICLE):
            raise ValueError(f"{what}: {info.model_identifier!r} is neither wheelrail's Track nor Vehicle FMU")
        if info.model_identifier in found:
            raise ValueError(f"{what}: a second {info.model_identifier} FMU")
        connectors = {c.get("name"): c.get("kind") for c in comp.iter(_q(SSD, "Connector"))}
        found[info.model_identifier] = _Component(name, info, connectors, _bindings(comp, files, what))
    missing = [m for m in (TRACK, VEHICLE) if m not in found]
    if missing:
        raise ValueError(f"the SSP has no {' and no '.join(missing)} FMU component")
    return found


def _check_connections(system: ET.Element, comps: Mapping[str, _Component]) -> None:
    names = {c.name: model for model, c in comps.items()}
    seen = set()
    for conn in system.iter(_q(SSD, "Connection")):
        start, end = names.get(conn.get("startElement")), names.get(conn.get("endElement"))
        link = (start, conn.get("startConnector"), end, conn.get("endConnector"))
        if link not in CONNECTIONS:
            raise ValueError(f"SSP connection {conn.get('startElement')}.{conn.get('startConnector')} -> "
                             f"{conn.get('endElement')}.{conn.get('endConnector')} is not one wheelrail couples "
                             "(Vehicle.P -> Track.P, Track.u_rail -> Vehicle.u_rail)")
        if len(conn):
            raise ValueError(f"SSP connection {link}: transformations are not supported")
        seen.add(link)
    for link in CONNECTIONS:
        if link not in seen:
            raise ValueError(f"the SSP does not connect {link[0]}.{link[1]} -> {link[2]}.{link[3]}")


def _effective(comp: _Component) -> dict[str, Any]:
    """Every parameter value the FMU would run with: its start values, then the SSP's."""
    for name in comp.values:
        var = comp.info.variables.get(name)
        if var is None:
            raise ValueError(f"SSP component {comp.name!r}: the FMU has no variable `{name}`")
        if var.causality != "parameter":
            raise ValueError(f"SSP component {comp.name!r}: `{name}` is an {var.causality}, "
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
        raise ValueError(f"SSP DefaultExperiment startTime = {node.get('startTime')}: the wheel starts at "
                         "x = 0 at t = 0, so it must be 0")
    if node.get("stopTime") is not None:
        data["tend"] = float(node.get("stopTime"))
    algorithm = node.find(f".//{{{OSP}}}FixedStepAlgorithm")
    if algorithm is not None and algorithm.get("baseStepSize") is not None:
        data["step"] = float(algorithm.get("baseStepSize"))
    return data


def _annotation(root: ET.Element) -> dict[str, Any]:
    """The scenario keys of the wheelrail annotation (JSON values), if there is one."""
    fields = {f.name for f in dataclasses.fields(Scenario)}
    data: dict[str, Any] = {}
    for ann in root.findall(f"{{{SSD}}}Annotations/{{{SSC}}}Annotation"):
        if ann.get("type") != WHEELRAIL:
            continue
        for key in ann.iter(_q(WHEELRAIL, "Key")):
            name = key.get("name")
            if name not in fields:
                raise ValueError(f"SSP wheelrail annotation: unknown scenario key `{name}`")
            try:
                data[name] = json.loads(key.get("value", ""))
            except json.JSONDecodeError:
                raise ValueError(f"SSP wheelrail annotation: key `{name}` has no JSON value: "
                                 f"{key.get('value')!r}") from None
    return data


def _track_keys(values: Mapping[str, Any], data: dict[str, Any]) -> str:
    """Scenario keys from the Track's parameter values; returns the Track's `initial`."""
    for name, value in values.items():
        if name in ("input_mode", "initial", "e", "profile_file"):
            continue
        data[_scenario_key(name)] = value
    if values.get("profile_file"):
        data["irregularity"], data["profile_file"] = "profile", values["profile_file"]
    elif values.get("e", 0.0) != 0.0:
        data["irregularity"], data["e"] = "corrugation", values["e"]
    elif data.get("irregularity") == "corrugation":
        data["e"] = 0.0
    else:
        data["irregularity"] = "none"
    return str(values.get("initial", "rest"))


def _vehicle_keys(values: Mapping[str, Any], data: dict[str, Any]) -> None:
    chain: dict[str, dict[int, float]] = {"m": {}, "k": {}, "c_vehicle": {}}
    for name, value in values.items():
        match = CHAIN.match(name)
        if match:
            chain[CHAIN_KEY[match.group(1)]][int(match.group(2))] = value
        elif name != "input_mode":
            data[_scenario_key(name)] = value
    for key, entries in chain.items():
        data[key] = [entries[i] for i in sorted(entries)]


def load_ssp(path: str | Path) -> Scenario:
    """The scenario of an SSP holding wheelrail's Track and Vehicle FMUs (see the module
    docstring).  Raises ValueError naming what does not fit."""
    with _Files(path) as files:
        try:
            root = ET.fromstring(files.read(files.ssd_name, "SSP"))
        except ET.ParseError as exc:
            raise ValueError(f"SSP {Path(path).name}: invalid XML in {files.ssd_name}: {exc}") from None
        if root.tag != _q(SSD, "SystemStructureDescription"):
            raise ValueError(f"SSP {Path(path).name}: {files.ssd_name} is not an SSP 1.0 SystemStructureDescription")
        system = root.find(_q(SSD, "System"))
        if system is None:
            raise ValueError(f"SSP {Path(path).name}: no ssd:System")
        comps = _components(system, files)
    _check_connections(system, comps)
    data: dict[str, Any] = {"name": root.get("name") or Path(path).stem}
    data.update(_annotation(root))
    data.update(_experiment(root))
    track_initial = _track_keys(_effective(comps[TRACK]), data)
    _vehicle_keys(_effective(comps[VEHICLE]), data)
    if data.get("track_model") == "dynamic" and track_initial != data.get("initial"):
        raise ValueError(f"SSP: Track `initial` = {track_initial!r} and Vehicle `initial` = "
                         f"{data.get('initial')!r} differ; a wheelrail scenario has one `initial`")
    try:
        return from_dict(data)
    except ValueError as exc:
        raise ValueError(f"SSP {Path(path).name}: {exc}") from None
