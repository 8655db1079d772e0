"""Build the standalone Track.fmu and Vehicle.fmu: C99 sources and data, no Python at run time.

Python stays the builder: it fits the dynamic track's receptance (track_model.realisation),
writes the variable table and the model's data as C (``wr_data.c``), and compiles the C
sources of :data:`SOURCE_DIR` (the FMI 2.0 layer ``wr_fmi2.c``, ``wr_state.c`` and the model, ``wr_track.c``
or ``wr_vehicle.c``) with the native layer's FMI 2.0 declaration header into
``binaries/linux64/<id>.so``.  The FMU carries those sources in ``sources/`` with
``sources/buildDescription.xml`` and lists them in modelDescription.xml's ``<SourceFiles>``,
so any host can rebuild it.  The variables (names, units, causality) are the Python FMUs'
(:mod:`wheelrail.model.fmu_variables`); a parameter that would need Python to recompute (v,
the track parameters, the track model) is fixed at its built value: fmi2Set* of another value
is fmi2Error, naming the parameter and saying to rebuild.

Phase 1 (:func:`check_supported`): one contact, the chain vehicle, the irregularities "none"
and "corrugation", no wheel flats, no vehicle FMU of another tool.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

from wheelrail import __version__
from wheelrail.atomic import atomic_path
from wheelrail.cosim.component import InputMode
from wheelrail.errors import ScenarioError
from wheelrail.model.build_record import CHAIN, MODEL_DESCRIPTION, BuildRecord
from wheelrail.model.choices import IrregularityKind, TrackModel
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.model.fmu_variables import INPUT, OUTPUT, PARAMETER, Var, track_variables, vehicle_variables
from wheelrail.model.scenario import Scenario

from .model_structure import complete_model_description

HERE = Path(__file__).resolve().parent
SOURCE_DIR = HERE / "standalone"
#: The FMI 2.0 declarations: the native layer's one header, shipped in every FMU's sources.
FMI2_HEADER = HERE / "native" / "fmi2_types.h"
COMMON_SOURCES = ("wr_fmu.h", "wr_instance.h", "wr_fmi2.c", "wr_state.c")
MODEL_SOURCES = {"Track": "wr_track.c", "Vehicle": "wr_vehicle.c"}
#: Generated per build; the GUID file is left out of the content GUID (it holds it).
DATA_FILE, GUID_FILE = "wr_data.c", "wr_guid.c"
PLATFORM = "linux64"
#: The compiler flags of a build here (C99, every warning an error, position-independent).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared", "-fvisibility=hidden")
#: The date of every zip entry (fixed: the same content, the same FMU file).
ENTRY_DATE = (2020, 1, 1, 0, 0, 0)

#: The accepted values of each String parameter, in the order the C code numbers them.
CHOICES: dict[str, tuple[str, ...]] = {
    "input_mode": ("sample", "step-end"),
    "hold": ("linear", "end"),
    "initial": ("rest", "static"),
    "track_model": ("quasi-static", "dynamic"),
    "contact": ("permanent", "linear", "hertz"),
    "gravity": ("wheel", "each"),
    "profile_file": ("",),  # phase 1: no measured profile
    "psd": ("",),  # phase 1: no random irregularity
}
#: Track parameters that a rebuild must change (the receptance fit or alpha(0; v) depend on
#: them; phase 1 refuses flats and profiles): fmi2Set* of another value is fmi2Error.
TRACK_BUILD = ("E", "I", "rho", "K0", "c", "G_P", "H_P", "v", "track_model", "profile_file", "psd", "flat_length[1]")
#: Parameters that may change between steps (the C code refactors what depends on them).
TRACK_TUNABLE = ("e",)
VEHICLE_TUNABLE_PREFIXES = ("m[", "k[", "c[")
VEHICLE_TUNABLE = ("C_H", "k_c")
#: The C kinds of wr_fmu.h.
_FREE, _BUILD, _TUNABLE = "WR_FREE", "WR_BUILD", "WR_TUNABLE"


class StandaloneUnsupported(ScenarioError):
    """A scenario outside what the standalone FMUs support yet."""


def check_supported(scenario: Scenario) -> None:
    """Refuse, naming the key, a scenario outside phase 1 (see the module docstring)."""
    def refuse(key: str, value: object) -> None:
        raise StandaloneUnsupported(f"scenario key `{key}` = {value!r} is not yet supported by the standalone FMUs",
                                    key=key)

    if scenario.vehicle.vehicle_fmu:
        refuse("vehicle_fmu", scenario.vehicle.vehicle_fmu)
    if scenario.vehicle.vehicle_file:
        refuse("vehicle_file", scenario.vehicle.vehicle_file)
    if scenario.n_contacts != 1:
        refuse("contacts", scenario.n_contacts)
    if scenario.irregularity.kind not in (IrregularityKind.NONE, IrregularityKind.CORRUGATION):
        refuse("irregularity", str(scenario.irregularity.kind))
    if scenario.irregularity.psd:
        refuse("psd", scenario.irregularity.psd)
    if any(scenario.irregularity.flat_length):
        refuse("flat_length", list(scenario.irregularity.flat_length))


@dataclass(frozen=True)
class CVar:
    """One row of the C variable table."""

    var: Var
    kind: str
    start: float | int | str

    @property
    def fmi_type(self) -> str:
        v = self.var
        return "String" if v.is_string else "Boolean" if v.is_boolean else "Integer" if v.is_integer else "Real"


def _table(rows: Sequence[Var], values: Mapping[str, object], kind_of) -> list[CVar]:  # noqa: ANN001
    table = []
    for var in rows:
        start = values.get(var.name, var.default) if var.causality != OUTPUT else None
        if var.is_string and start not in CHOICES[var.name]:
            raise StandaloneUnsupported(f"parameter `{var.name}` = {start!r} is not yet supported by the standalone "
                                        "FMUs", key=var.key)
        table.append(CVar(var, kind_of(var.name) if var.causality == PARAMETER else _FREE, start))
    return table


def track_table(scenario: Scenario, input_mode: InputMode = InputMode.SAMPLE) -> list[CVar]:
    """Track.fmu's variables (the Python Track.fmu's), start values from ``scenario``."""
    def kind(name: str) -> str:
        return _BUILD if name in TRACK_BUILD else _TUNABLE if name in TRACK_TUNABLE else _FREE

    return _table(track_variables(1), track_parameters(scenario, input_mode), kind)


def vehicle_table(scenario: Scenario, input_mode: InputMode = InputMode.SAMPLE) -> list[CVar]:
    """Vehicle.fmu's variables (the Python chain Vehicle.fmu's), start values from ``scenario``."""
    def kind(name: str) -> str:
        return _TUNABLE if name.startswith(VEHICLE_TUNABLE_PREFIXES) or name in VEHICLE_TUNABLE else _FREE

    return _table(vehicle_variables(scenario.n_masses), vehicle_parameters(scenario, input_mode), kind)


# -- C data --------------------------------------------------------------------------------
def _c_number(x: float) -> str:
    text = repr(float(x))
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"cannot write {text} into the C data")
    return text if any(c in text for c in ".e") else text + ".0"


def _c_array(name: str, values: Sequence[float]) -> str:
    body = ", ".join(_c_number(v) for v in values) or "0.0"  # C has no empty arrays
    return f"const double {name}[] = {{{body}}};\n"


def _c_table(table: Sequence[CVar]) -> str:
    lines, choices = [], []
    for i, row in enumerate(table):
        var = row.var
        if var.is_string:
            names = ", ".join(json.dumps(c) for c in CHOICES[var.name])
            choices.append(f"static const char *const choices_{i}[] = {{{names}, NULL}};")
            start, ref = str(CHOICES[var.name].index(row.start)) + ".0", f"choices_{i}"
        else:
            start, ref = ("0.0" if row.start is None else _c_number(float(row.start))), "NULL"
        ctype = {"Real": "WR_REAL", "Integer": "WR_INTEGER", "Boolean": "WR_BOOLEAN",
                 "String": "WR_STRING"}[row.fmi_type]
        causality = {PARAMETER: "WR_PARAMETER", INPUT: "WR_INPUT", OUTPUT: "WR_OUTPUT"}[var.causality]
        lines.append(f"    {{{json.dumps(var.name)}, {ctype}, {causality}, {row.kind}, {start}, {ref}}},")
    return "\n".join([*choices, "const WrVar wr_vars[] = {", *lines, "};", f"const int wr_n_vars = {len(table)};", ""])


def track_data(scenario: Scenario) -> str:
    """The C of the track's response: alpha(0; v), or the dynamic fit's poles and residues."""
    from wheelrail.model.assemble import track_setup

    response = track_setup(scenario).response
    out = [f"const double wr_track_alpha0 = {_c_number(_alpha0(scenario))};\n"]
    if scenario.track.track_model == TrackModel.DYNAMIC:
        fit = response.fit
        out.append(f"const int wr_track_n_poles = {fit.poles.size};\n")
        out.append(_c_array("wr_track_poles", [x for p in fit.poles for x in (p.real, p.imag)]))
        out.append(_c_array("wr_track_residues", [x for r in fit.residues for x in (r.real, r.imag)]))
        out.append(_c_array("wr_track_mult", fit.mult.tolist()))
    else:
        out.append("const int wr_track_n_poles = 0;\n")
        out += [_c_array(name, []) for name in ("wr_track_poles", "wr_track_residues", "wr_track_mult")]
    return "".join(out)


def _alpha0(scenario: Scenario) -> float:
    from track_model.receptance import alpha0

    return alpha0(scenario.track.params, scenario.track.v)


# -- modelDescription.xml --------------------------------------------------------------------
def _model_description(fmu: str, table: Sequence[CVar], scenario: Scenario, sources: Sequence[str],
                       description: str) -> ET.Element:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": fmu, "guid": "", "description": description,
        "generationTool": f"wheelrail {__version__} (standalone C)", "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": fmu, "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(files, "File", name=name)
    logs = ET.SubElement(root, "LogCategories")
    for name in ("logStatusError", "logAll"):
        ET.SubElement(logs, "Category", name=name)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(scenario.run.tend),
                  stepSize=repr(scenario.run.step))
    variables = ET.SubElement(root, "ModelVariables")
    for vr, row in enumerate(table):
        var = row.var
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": var.causality,
                 "variability": ("tunable" if row.kind == _TUNABLE else "fixed") if var.causality == PARAMETER
                 else "continuous" if row.fmi_type == "Real" else "discrete"}
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        typed = ET.SubElement(sv, row.fmi_type)
        if var.causality != OUTPUT:
            start = row.start
            typed.set("start", start if var.is_string else ("true" if start else "false") if var.is_boolean
                      else str(int(start)) if var.is_integer else repr(float(start)))
    return root


def _guid(md: bytes, sources: Mapping[str, bytes]) -> str:
    """A GUID from the content: the modelDescription (without GUID) and every source file."""
    h = hashlib.sha256(md)
    for name in sorted(sources):
        h.update(b"\0" + name.encode() + b"\0" + sources[name])
    return str(uuid.UUID(bytes=h.digest()[:16], version=5))


def build_description(fmu: str, sources: Sequence[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0 layout, read by fmpy.build): every .c, libm."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=fmu)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def compile_sources(source_dir: str | Path, output: str | Path, extra_flags: Sequence[str] = ()) -> Path:
    """``cc`` over every .c of ``source_dir`` (the FMU's own sources/) into ``output``."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("no C compiler (cc or gcc) to build a standalone FMU")
    source_dir = Path(source_dir)
    files = sorted(p.name for p in source_dir.glob("*.c"))  # relative: no build folder in the binary
    command = [cc, *CFLAGS, *extra_flags, "-I", ".", "-o", str(Path(output).resolve()), *files, "-lm"]
    proc = subprocess.run(command, capture_output=True, text=True, cwd=source_dir)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {source_dir} failed:\n{proc.stderr}")
    return Path(output)


def _write_fmu(fmu: str, dest: Path, table: Sequence[CVar], data: str, scenario: Scenario, description: str,
               record: BuildRecord) -> Path:
    sources = {name: (SOURCE_DIR / name).read_bytes() for name in (*COMMON_SOURCES, MODEL_SOURCES[fmu])}
    sources[FMI2_HEADER.name] = FMI2_HEADER.read_bytes()
    sources[DATA_FILE] = ("/* Generated by fmu_src/standalone_build.py: the variable table and the model's data. */\n"
                          '#include "wr_fmu.h"\n\n' + _c_table(table) + data).encode()
    names = sorted([*sources, GUID_FILE])
    root = _model_description(fmu, table, scenario, names, description)
    record = replace(record, source=hashlib.sha256(b"".join(sources[n] for n in sorted(sources))).hexdigest()[:16],
                     version=__version__)
    md = complete_model_description(ET.tostring(root, encoding="UTF-8", xml_declaration=True),
                                    [row.var for row in table], record)
    guid = _guid(md, sources)
    root = ET.fromstring(md)
    root.set("guid", guid)
    md = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    sources[GUID_FILE] = f'#include "wr_fmu.h"\n\nconst char wr_guid[] = "{guid}";\n'.encode()
    with tempfile.TemporaryDirectory(prefix="wheelrail_standalone_") as tmp:
        src = Path(tmp, "sources")
        src.mkdir()
        for name, content in sources.items():
            (src / name).write_bytes(content)
        binary = compile_sources(src, Path(tmp, f"{fmu}.so"))
        entries = [(MODEL_DESCRIPTION, md), (f"binaries/{PLATFORM}/{fmu}.so", binary.read_bytes())]
        entries += [(f"sources/{name}", sources[name]) for name in sorted(sources)]
        entries.append(("sources/buildDescription.xml", build_description(fmu, names)))
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(dest) as target, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
            for name, content in entries:
                info = zipfile.ZipInfo(name, ENTRY_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, content)
    return dest


def build_standalone_track(scenario: Scenario, dest: str | Path) -> Path:
    """Write the standalone Track.fmu of ``scenario`` (file ``dest``)."""
    check_supported(scenario)
    what = "dynamic (pole-residue realisation of the moving Green's function)" \
        if scenario.track.track_model == TrackModel.DYNAMIC else "quasi-static (Eq. 5, w0 = alpha(0; v) P)"
    description = (f"Standalone C Track.fmu (no Python at run time): the rail on a Pasternak-Winkler "
                   f"foundation under the moving contact force P, {what}, v = {scenario.track.v:g} m/s fixed at build "
                   "time, with the corrugation of Eq. 18 under the wheel. Input P [N]; outputs w0, z, u_rail = "
                   "w0 + z [m]. input_mode \"sample\" (standard FMI, direct feedthrough) or \"step-end\".")
    return _write_fmu("Track", Path(dest), track_table(scenario), track_data(scenario), scenario, description,
                      BuildRecord("Track", contacts=1))


def build_standalone_vehicle(scenario: Scenario, dest: str | Path) -> Path:
    """Write the standalone (chain) Vehicle.fmu of ``scenario`` (file ``dest``)."""
    check_supported(scenario)
    n = scenario.n_masses
    description = (f"Standalone C Vehicle.fmu (no Python at run time): a chain of {n} masses (mass 1 = wheel) "
                   "integrated with Newmark's average-acceleration rule, the contact force implicit at the step "
                   "end; contact permanent, linear or Hertz with loss of contact. Input u_rail [m]; outputs P [N], "
                   "w[1..N] [m]. m, k, c, C_H and k_c are tunable. input_mode \"sample\" or \"step-end\".")
    return _write_fmu("Vehicle", Path(dest), vehicle_table(scenario), f"const int wr_vehicle_n = {n};\n",
                      scenario, description, BuildRecord("Vehicle", CHAIN, n))


def build_standalone_fmus(scenario: Scenario, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``out_dir``/Track.fmu and ``out_dir``/Vehicle.fmu, standalone, for ``scenario``."""
    check_supported(scenario)
    out = Path(out_dir)
    return build_standalone_track(scenario, out / "Track.fmu"), build_standalone_vehicle(scenario, out / "Vehicle.fmu")
