"""What an FMU was built for, recorded in its modelDescription.xml and checked before use.

Each FMU wheelrail builds carries, under ``VendorAnnotations/Tool[@name="wheelrail"]``, a
``<Build>`` element with the attributes of :class:`BuildRecord`.  Before a run, an SSP
export or a sweep uses FMUs, the FMI host side compares the record with what the scenario
needs (:meth:`BuildRecord.mismatch`) and refuses FMUs built for another vehicle.
"""
from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..errors import ScenarioError
from .choices import FmiVersion, FmuKind
from .scenario import Scenario

TOOL = "wheelrail"
MODEL_DESCRIPTION = "modelDescription.xml"
#: What a Vehicle FMU can be built as.
CHAIN, FILE = "chain", "file"


@dataclass(frozen=True)
class BuildRecord:
    """fmu: "Track" | "Vehicle" | "WheelRail"; vehicle: "chain" (n_dofs masses) | "file"
    (a vehicle file, by the digest of its contents) | "" (Track: any vehicle); contacts:
    wheel-rail contacts; source: digest of the code the FMU carries; version: wheelrail's;
    kind: "python" (a pythonfmu slave) | "standalone" (C99 and data, fmu_src.standalone_build;
    read as "python" from the records written before kinds were recorded); fmi: the FMI version,
"2.0" | "3.0" (modelDescription's fmiVersion; "2.0" in records written before it was recorded)."""

    fmu: str
    vehicle: str = ""
    n_dofs: int = 0
    vehicle_digest: str = ""
    contacts: int = 1
    source: str = ""
    version: str = ""
    kind: str = FmuKind.PYTHON.value
    fmi: str = FmiVersion.FMI2.standard

    @classmethod
    def vehicle_of(cls, scenario: Scenario) -> "BuildRecord":
        """The record a Vehicle FMU for ``scenario`` must have (source and version aside)."""
        spec = scenario.vehicle.spec
        if spec is None:
            return cls("Vehicle", CHAIN, scenario.n_masses)
        return cls("Vehicle", FILE, spec.n, spec.digest(), contacts=spec.n_contacts)

    def describe(self) -> str:
        """In words, for messages: "a chain of 3 masses", "the vehicle file resilient... (digest)"."""
        if self.fmu == "Track":
            return f"a track with {self.contacts} contact(s)"
        if self.vehicle == CHAIN:
            return f"a chain of {self.n_dofs} masses"
        if self.vehicle == FILE:
            return f"a vehicle file of {self.n_dofs} DOFs with contents digest {self.vehicle_digest}"
        return "an unknown vehicle"

    def mismatch(self, wanted: "BuildRecord") -> str | None:
        """Why this FMU does not fit ``wanted`` (None if it does); source and version ignored."""
        keys = ("fmu", "vehicle", "n_dofs", "vehicle_digest", "contacts", "kind", "fmi")
        if all(getattr(self, k) == getattr(wanted, k) for k in keys):
            return None
        if self.fmi != wanted.fmi:
            return (f"it is an FMI {self.fmi} FMU built for {self.describe()}, the run needs an FMI {wanted.fmi} "
                    f"FMU built for {wanted.describe()}")
        if self.kind != wanted.kind:
            return (f"it is a {self.kind} FMU built for {self.describe()}, the run needs a {wanted.kind} FMU "
                    f"built for {wanted.describe()}")
        return f"it was built for {self.describe()}, the scenario needs {wanted.describe()}"

    # -- XML ----------------------------------------------------------------------------
    def to_element(self) -> ET.Element:
        tool = ET.Element("Tool", name=TOOL)
        ET.SubElement(tool, "Build", {k: str(v) for k, v in asdict(self).items()})
        return tool

    @classmethod
    def from_model_description(cls, root: ET.Element) -> "BuildRecord | None":
        """The record of a parsed modelDescription.xml, or None if it has none."""
        node = root.find(f".//Tool[@name='{TOOL}']/Build")  # FMI 2.0 VendorAnnotations, FMI 3.0 Annotations
        if node is None:
            return None
        types = {f.name: f.type for f in fields(cls)}
        values = {}
        for key, text in node.attrib.items():
            if key in types:
                values[key] = int(text) if types[key] == "int" else text
        return cls(**values)


def model_description_root(fmu: bytes | str | Path, what: str,
                           error: type[ScenarioError] = ScenarioError) -> ET.Element:
    """The parsed modelDescription.xml of an FMU (its path or its bytes), for what fmpy's
    ``read_model_description`` does not keep (the build record); ``error`` (a ScenarioError,
    e.g. InterfaceError) naming ``what`` if it is not an FMU."""
    source = io.BytesIO(fmu) if isinstance(fmu, bytes) else fmu
    try:
        with zipfile.ZipFile(source) as archive:
            return ET.fromstring(archive.read(MODEL_DESCRIPTION))
    except zipfile.BadZipFile:
        raise error(f"{what} is not an FMU (not a zip archive)") from None
    except KeyError:
        raise error(f"{what} is not an FMU (no {MODEL_DESCRIPTION})") from None
    except ET.ParseError as exc:
        raise error(f"{what}: invalid {MODEL_DESCRIPTION}: {exc}") from None
