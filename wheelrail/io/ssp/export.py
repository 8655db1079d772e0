"""SSP 1.0 (System Structure and Parameterization) export of a scenario (and the docstring
of the whole SSP mapping; reading is :mod:`wheelrail.io.ssp.load`).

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

The parameters are those :func:`wheelrail.model.fmu_parameters.parameters` gives, with
``input_mode = "sample"`` (standard FMI semantics, what a host without a loop solver
needs); the Vehicle.fmu is the scenario's own (its chain, or its vehicle file).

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

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Mapping

from ...atomic import atomic_path
from ...cosim.component import InputMode
from ...errors import InterfaceError
from ...model.choices import FmuKind
from ...model.fmu_parameters import TRACK, VEHICLE, parameters, track_keys, track_parameters, vehicle_keys
from ...model.scenario import Scenario
from .format import (EXPERIMENT_KEYS, OSP, SSC, SSD, SSD_NAME, SSP1_TYPES, SSV, WHEELRAIL, FmuInfo, connections,
                     read_fmu_info)
from .format import qname as _q
from . import foreign


def _ssp_parameters(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """The FMU parameter values of ``scenario`` with standard FMI input semantics (a vehicle
    FMU's: its start values, :mod:`wheelrail.io.ssp.foreign`)."""
    if scenario.vehicle.vehicle_fmu:
        return {TRACK: track_parameters(scenario, InputMode.SAMPLE),
                VEHICLE: dict(scenario.vehicle.vehicle_fmu_parameters)}
    return parameters(scenario, InputMode.SAMPLE)


def _scenario_extras(scenario: Scenario) -> dict[str, Any]:
    """Scenario keys that neither an FMU parameter nor the experiment carries."""
    values = _ssp_parameters(scenario)
    carried = set(track_keys(values[TRACK])) | set(vehicle_keys(values[VEHICLE]))
    carried |= {"e", "profile_file", *EXPERIMENT_KEYS}
    extras = {k: v for k, v in scenario.to_dict().items() if k not in carried}
    return foreign.annotation_extras(scenario, extras) if scenario.vehicle.vehicle_fmu else extras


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
        if var.dimensions or var.type not in SSP1_TYPES:
            what = f"an array ({var.type})" if var.dimensions else f"of FMI 3.0 type {var.type}"
            raise InterfaceError(
                f"{name}.fmu's {var.causality} `{var.name}` is {what}, which an SSP 1.0 connector cannot express "
                f"(SSP 1.0 connects scalars of type Real, Integer, Boolean or String); export the FMI 2.0 "
                f"FMUs instead (--fmi 2), whose per-contact variables are scalars")
        connector = ET.SubElement(connectors, _q(SSD, "Connector"), name=var.name, kind=var.causality)
        attrs = {"unit": var.unit} if var.unit else {}
        ET.SubElement(connector, _q(SSC, var.type), attrs)
        used_units |= {var.unit} if var.unit else set()
    missing = sorted(set(values) - set(info.variables))
    if missing:
        raise InterfaceError(f"{name}.fmu has no parameter {', '.join(missing)}")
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
    links = ET.SubElement(system, _q(SSD, "Connections"))
    plain = [(*link, 1.0, 0.0) for link in connections(scenario.n_contacts)]
    pairs = foreign.links(scenario) if scenario.vehicle.vehicle_fmu else plain
    for start, start_conn, end, end_conn, factor, offset in pairs:
        link = ET.SubElement(links, _q(SSD, "Connection"), startElement=start, startConnector=start_conn,
                             endElement=end, endConnector=end_conn)
        foreign.add_transformation(link, factor, offset, SSC)  # a vehicle FMU's signs and units
    if used:
        units = ET.SubElement(root, _q(SSD, "Units"))
        all_units = {k: v for info in infos.values() for k, v in info.units.items()}
        factors = foreign.unit_factors(scenario) if scenario.vehicle.vehicle_fmu else {}
        for name in sorted(used):
            unit = ET.SubElement(units, _q(SSC, "Unit"), name=name)
            ET.SubElement(unit, _q(SSC, "BaseUnit"),
                          {**{k: str(e) for k, e in all_units.get(name, {}).items()}, **factors.get(name, {})})
    experiment = ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime="0.0", stopTime=repr(scenario.run.tend))
    osp = ET.SubElement(ET.SubElement(experiment, _q(SSD, "Annotations")), _q(SSC, "Annotation"),
                        type="com.opensimulationplatform")
    ET.SubElement(ET.SubElement(osp, _q(OSP, "Algorithm")), _q(OSP, "FixedStepAlgorithm"),
                  baseStepSize=repr(scenario.run.step))
    annotation = ET.SubElement(ET.SubElement(root, _q(SSD, "Annotations")), _q(SSC, "Annotation"),
                               type=WHEELRAIL)
    keys = ET.SubElement(annotation, _q(WHEELRAIL, "Scenario"))
    for key, value in _scenario_extras(scenario).items():  # values as JSON: types survive
        ET.SubElement(keys, _q(WHEELRAIL, "Key"), name=key, value=json.dumps(value))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(scenario: Scenario, out_path: str | Path, fmu_dir: str | Path | None = None,
               fmus: FmuKind | str = FmuKind.PYTHON) -> Path:
    """Write the SSP 1.0 archive of ``scenario`` to ``out_path`` (atomically) and return it.
    The FMUs are the scenario's (its chain or its vehicle file), of kind ``fmus`` (python:
    pythonfmu's; standalone: the C99 ones, fmu_src.standalone_build), from ``fmu_dir``
    (checked against the scenario) or else built (the Python ones in wheelrail's FMU cache);
    a ``vehicle_fmu`` is shipped as it is, as resources/Vehicle.fmu (Python kind only)."""
    import tempfile

    from ...host.cache import ensure_fmus  # builds FMUs: pythonfmu only when exporting
    from ...host.standalone import standalone_pair

    with tempfile.TemporaryDirectory(prefix="wheelrail_ssp_") as tmp:
        if FmuKind(fmus) is FmuKind.STANDALONE:
            paths = standalone_pair(scenario, fmu_dir or tmp, build=fmu_dir is None)
        else:
            paths = ensure_fmus(scenario, fmu_dir)
        fmus_by_name = dict(zip((TRACK, VEHICLE), paths))
        infos = {name: read_fmu_info(path) for name, path in fmus_by_name.items()}
        ssd = system_structure(scenario, infos)
        out = Path(out_path)
        with atomic_path(out) as target, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(SSD_NAME, ssd)
            for name, path in fmus_by_name.items():
                archive.write(path, f"resources/{name}.fmu")
    return out

