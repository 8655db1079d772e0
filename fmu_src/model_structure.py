"""Post-processing of pythonfmu's modelDescription.xml at build time.

pythonfmu 0.7 writes no units and a ModelStructure that lists the outputs without
dependencies (importers then assume every output depends on every input) and no
InitialUnknowns.  :func:`complete_model_description` adds, from the variable table:

* UnitDefinitions (with SI base-unit exponents where they are integers) and the ``unit``
  attribute of every Real variable that has one;
* ModelStructure/Outputs with the direct (feedthrough) dependencies of each output on the
  inputs, e.g. Track ``w0`` on ``P``; an output without any gets ``dependencies=""``;
* ModelStructure/InitialUnknowns: every output (initial = "calculated"), without a
  ``dependencies`` attribute, i.e. it may depend on every input and parameter;
* VendorAnnotations with wheelrail's build record (:mod:`wheelrail.model.build_record`).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Sequence

from wheelrail.model.build_record import BuildRecord
from wheelrail.model.fmu_variables import CALCULATED, OUTPUT, Var

#: Children of fmiModelDescription that precede UnitDefinitions, and VendorAnnotations
#: (FMI 2.0 schema order).
_BEFORE_UNITS = ("ModelExchange", "CoSimulation")
_BEFORE_VENDOR = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
                  "DefaultExperiment")

#: Exponents of the SI base units of every unit used (FMI 2.0 UnitDefinitions/BaseUnit).
#: N/m1.5 has a half-integer exponent of m, which BaseUnit (integers) cannot express.
UNITS: dict[str, dict[str, int] | None] = {
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m4": {"m": 4},
    "kg/m": {"kg": 1, "m": -1},
    "N/m2": {"kg": 1, "m": -1, "s": -2},
    "N.s/m2": {"kg": 1, "m": -1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m": {"m": 1},
    "s": {"s": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m1.5": None,
    "m2": {"m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "1": None,  # dimensionless (the discrete rail's shear coefficient)
}


def complete_model_description(
    xml: bytes, table: Sequence[Var], record: BuildRecord, description: str | None = None
) -> bytes:
    """Return ``xml`` with units, a truthful ModelStructure for the variables of ``table``
    and the build ``record`` (and the model's ``description`` replaced, if given)."""
    root = ET.fromstring(xml)
    if description is not None:
        root.set("description", description)
    by_name = {v.name: v for v in table}
    scalars = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): i for i, sv in enumerate(scalars, start=1)}
    missing = set(by_name) ^ set(index)
    if missing:
        raise ValueError(f"modelDescription and variable table disagree on {sorted(missing)}")

    _add_units(root, scalars, by_name)
    _add_calculated_starts(scalars, by_name)
    _add_record(root, record)

    old = root.find("ModelStructure")
    if old is not None:
        root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in table if v.causality == OUTPUT]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for var in outputs:
            deps = " ".join(str(index[name]) for name in var.depends_on)
            ET.SubElement(node, "Unknown", index=str(index[var.name]), dependencies=deps)
        node = ET.SubElement(structure, "InitialUnknowns")
        for var in outputs + [v for v in table if v.causality == CALCULATED]:
            ET.SubElement(node, "Unknown", index=str(index[var.name]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _add_units(root: ET.Element, scalars: list[ET.Element], by_name: dict[str, Var]) -> None:
    used = []
    for sv in scalars:
        var, real = by_name[sv.get("name")], sv.find("Real")
        if var.unit is not None and real is not None:
            real.set("unit", var.unit)
            if var.unit not in used:
                used.append(var.unit)
    if not used:
        return
    units = ET.Element("UnitDefinitions")
    for name in used:
        unit = ET.SubElement(units, "Unit", name=name)
        base = UNITS[name]
        if base:
            ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in base.items()})
    position = max(i for i, child in enumerate(root) if child.tag in _BEFORE_UNITS) + 1
    root.insert(position, units)


def _add_record(root: ET.Element, record: BuildRecord) -> None:
    vendor = root.find("VendorAnnotations")
    if vendor is None:
        vendor = ET.Element("VendorAnnotations")
        position = max(i for i, child in enumerate(root) if child.tag in _BEFORE_VENDOR) + 1
        root.insert(position, vendor)
    vendor.append(record.to_element())


def _add_calculated_starts(scalars: list[ET.Element], by_name: dict[str, Var]) -> None:
    """Calculated parameters with a value known at build time (a vehicle's contact
    positions): initial = "approx" with that start, so a host can read it from the XML."""
    for sv in scalars:
        var = by_name[sv.get("name")]
        if var.causality == CALCULATED and var.default is not None:
            sv.set("initial", "approx")
            kind = next(iter(sv))
            kind.set("start", repr(float(var.default)))
