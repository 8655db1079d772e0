"""Post-processing of pythonfmu's modelDescription.xml at build time.

pythonfmu 0.7 writes no units and a ModelStructure that lists the outputs without
dependencies (importers then assume every output depends on every input) and no
InitialUnknowns.  :func:`complete_model_description` adds, from the variable table:

* UnitDefinitions (with SI base-unit exponents where they are integers) and the ``unit``
  attribute of every Real variable that has one;
* ModelStructure/Outputs with the direct (feedthrough) dependencies of each output on the
  inputs, e.g. Track ``w0`` on ``P``; an output without any gets ``dependencies=""``;
* ModelStructure/InitialUnknowns: every output (initial = "calculated"), without a
  ``dependencies`` attribute, i.e. it may depend on every input and parameter.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Sequence

from .variables import OUTPUT, UNITS, Var

#: Children of fmiModelDescription that precede UnitDefinitions (FMI 2.0 schema order).
_BEFORE_UNITS = ("ModelExchange", "CoSimulation")


def complete_model_description(xml: bytes, table: Sequence[Var], description: str | None = None) -> bytes:
    """Return ``xml`` with units and a truthful ModelStructure for the variables of ``table``
    (and the model's ``description`` replaced, if given)."""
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
        for var in outputs:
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
