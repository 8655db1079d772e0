"""The FMI 3.0 kind of the standalone Track.fmu, Vehicle.fmu and WheelRail.fmu.

The same C model core and data as the FMI 2.0 standalone FMUs (:mod:`fmu_src.standalone_build`
writes both; ``wr_api.c`` and ``wr_state.c`` are shared), with the FMI 3.0 layer ``wr_fmi3.c``
instead of ``wr_fmi2.c``.  This module holds what differs:

* the variables: every per-contact variable (:data:`PER_CONTACT`: ``P``, ``w0``, ``z``,
  ``u_rail``, the wheel flats) is one Float64 array named without the ``[i]``, sized by the
  structural parameter ``n_contacts`` (UInt64, fixed by the build), also for one contact; the
  other variables keep their FMI 2.0 names; ``time`` is the independent variable.  FMI 2.0
  Real, Integer, Boolean, String become Float64, Int32, Boolean, String;
* the C table ``wr3_vars`` (wr_fmi3.h) mapping each value reference onto its rows of ``wr_vars``;
* modelDescription.xml (fmiVersion 3.0, one instantiationToken, units with display units,
  ModelStructure by value reference, the build record under ``Annotations``);
* the binary under ``binaries/x86_64-linux`` (FMI 3.0's platform tuple);
* sources/buildDescription.xml, the FMI 3.0 layout that both kinds carry (fmpy.build reads it).
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Callable, Sequence

from wheelrail import __version__
from wheelrail.model.build_record import TOOL, BuildRecord
from wheelrail.model.fmu_variables import CALCULATED, OUTPUT, track_variables
from wheelrail.model.scenario import Scenario

from .model_structure import UNITS

_TWO = {v.name for v in track_variables(2)}
#: The per-contact families: those the FMI 2.0 Track.fmu of two contacts names X[1], X[2].
PER_CONTACT = frozenset(name[:-3] for name in _TWO if name.endswith("[2]") and f"{name[:-3]}[1]" in _TWO)
#: The value references of the two variables outside the FMI 2.0 table.
TIME_VR, N_CONTACTS_VR = 0, 1
#: Display units (name, factor: value in the unit = factor * value in the display unit).
DISPLAY_UNITS = {"N": ("kN", 1000.0), "m": ("mm", 0.001)}
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
C_TYPE = {"Real": "WR_REAL", "Integer": "WR_INTEGER", "Boolean": "WR_BOOLEAN", "String": "WR_STRING"}
PLATFORM = "x86_64-linux"
API_SOURCES = ("wr_fmi3.h", "wr_fmi3.c", "wr_fmi3_memo.h", "wr_fmi3_memo.c", "wr_fmi3_other.c")


def groups(table: Sequence) -> list[tuple[str, list[int]]]:  # Sequence[CVar]
    """The FMI 3.0 variables of an FMI 2.0 table after ``time`` and ``n_contacts``: (name,
    rows), a per-contact array's rows consecutive and in element order."""
    out: list[tuple[str, list[int]]] = []
    where: dict[str, int] = {}
    for i, row in enumerate(table):
        base = row.var.name.partition("[")[0]
        name = base if base in PER_CONTACT else row.var.name
        if name in where:
            rows = out[where[name]][1]
            if rows[-1] != i - 1:
                raise ValueError(f"the elements of `{name}` are not consecutive in the variable table")
            rows.append(i)
        else:
            where[name] = len(out)
            out.append((name, [i]))
    return out


def is_array(name: str) -> bool:
    return name in PER_CONTACT


def c_data(table: Sequence, scenario: Scenario) -> str:
    """The C of ``wr3_vars`` (wr_fmi3.h) and the build's n_contacts."""
    lines = ["    {WR3_TIME, WR_REAL, 0, 1},", "    {WR3_N_CONTACTS, WR_UINT64, 0, 1},"]
    for _, rows in groups(table):
        lines.append(f"    {{WR3_ROWS, {C_TYPE[table[rows[0]].fmi_type]}, {rows[0]}, {len(rows)}}},")
    return "\n".join(['#include "wr_fmi3.h"', "const Wr3Var wr3_vars[] = {", *lines, "};",
                      f"const int wr3_n_vars = {len(lines)};",
                      f"const unsigned long long wr3_n_contacts = {scenario.n_contacts};", ""])


def _start_text(row) -> str:  # CVar
    var, start = row.var, row.start
    if var.is_boolean:
        return "true" if start else "false"
    return str(int(start)) if var.is_integer else repr(float(start))


def _array_description(text: str) -> str:
    """An array's description from its first element's: wheel i, X[i], no DOF of wheel 1."""
    text = re.sub(r" \(DOF \d+, [^)]*\)", "", text.replace("[1]", "[i]"))
    return re.sub(r"\bwheel 1\b", "wheel i", text) + " (element i: contact i)"


def _variable(parent: ET.Element, vr: int, name: str, rows: list[int], table: Sequence,
              variability: Callable[[object], str]) -> None:
    """The FMI 3.0 variable of ``table``'s ``rows`` (one, or an array's elements)."""
    first = table[rows[0]]
    var = first.var
    attrs = {"name": name, "valueReference": str(vr),
             "description": _array_description(var.description) if is_array(name) else var.description,
             "causality": var.causality, "variability": variability(first)}
    if var.causality == CALCULATED and var.default is not None:
        attrs["initial"] = "approx"
    node = ET.SubElement(parent, FMI3_TYPE[first.fmi_type], attrs)
    if var.unit is not None and first.fmi_type == "Real":
        node.set("unit", var.unit)
        if var.unit in DISPLAY_UNITS:
            node.set("displayUnit", DISPLAY_UNITS[var.unit][0])
    if var.is_string:
        ET.SubElement(node, "Start", value=first.start)
    elif var.causality == CALCULATED and var.default is not None:  # known at build time (a vehicle's a[i])
        node.set("start", " ".join(repr(float(table[i].var.default)) for i in rows))
    elif var.causality not in (OUTPUT, CALCULATED):
        node.set("start", " ".join(_start_text(table[i]) for i in rows))
    if is_array(name):
        ET.SubElement(node, "Dimension", valueReference=str(N_CONTACTS_VR))


def _units(root: ET.Element, table: Sequence) -> None:
    used = []
    for row in table:
        if row.var.unit is not None and row.fmi_type == "Real" and row.var.unit not in used:
            used.append(row.var.unit)
    if "s" not in used:
        used.append("s")  # time's
    units = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        unit = ET.SubElement(units, "Unit", name=name)
        if UNITS[name]:
            ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
        if name in DISPLAY_UNITS:
            display, factor = DISPLAY_UNITS[name]
            ET.SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))


def model_description(fmu: str, table: Sequence, scenario: Scenario, description: str, record: BuildRecord,
                      variability: Callable[[object], str]) -> bytes:
    """modelDescription.xml (FMI 3.0) of the FMU of ``table`` (an empty instantiationToken:
    the builder sets it from the content); ``variability(row)``: a row's FMI variability."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": fmu, "instantiationToken": "", "description": description,
        "generationTool": f"wheelrail {__version__} (standalone C)", "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": fmu, "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false"})
    _units(root, table)
    logs = ET.SubElement(root, "LogCategories")
    for name in ("logStatusError", "logAll"):
        ET.SubElement(logs, "Category", name=name)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(scenario.run.tend),
                  stepSize=repr(scenario.run.step))
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name="time", valueReference=str(TIME_VR), causality="independent",
                  variability="continuous", unit="s", description="Simulation time")
    ET.SubElement(variables, "UInt64", name="n_contacts", valueReference=str(N_CONTACTS_VR),
                  causality="structuralParameter", variability="fixed", start=str(scenario.n_contacts),
                  description="Number of wheel-rail contacts, the size of the per-contact arrays (fixed when "
                              "the FMU is built: rebuild it for another)")
    found = groups(table)
    vr_of = {}
    for vr, (name, rows) in enumerate(found, start=2):
        _variable(variables, vr, name, rows, table, variability)
        for i in rows:
            vr_of[table[i].var.name] = vr
    _structure(root, found, table, vr_of)
    annotations = ET.SubElement(ET.SubElement(root, "Annotations"), "Annotation", type=TOOL)
    annotations.append(record.to_element())
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _structure(root: ET.Element, found: list, table: Sequence, vr_of: dict[str, int]) -> None:
    structure = ET.SubElement(root, "ModelStructure")
    outputs, initial = [], []
    for vr, (_, rows) in enumerate(found, start=2):
        var = table[rows[0]].var
        if var.causality == OUTPUT:
            deps = sorted({vr_of[name] for i in rows for name in table[i].var.depends_on})
            outputs.append((vr, deps))
        if var.causality in (OUTPUT, CALCULATED):
            initial.append(vr)
    for vr, deps in outputs:
        ET.SubElement(structure, "Output", valueReference=str(vr), dependencies=" ".join(map(str, deps)))
    for vr in initial:
        ET.SubElement(structure, "InitialUnknown", valueReference=str(vr))


def build_description(fmu: str, sources: Sequence[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0 sec. 2.5.1; the FMI 2.0 FMUs carry it too, for fmpy.build):
    every .c of ``sources``, in C99, linked with libm."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=fmu)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
