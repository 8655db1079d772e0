"""Build the standalone Track.fmu and Vehicle.fmu: C99 sources and data, no Python at run time.

Python stays the builder: it fits the dynamic track's receptance (track_model.realisation),
writes the variable table and the model's data as C (``wr_data.c``), and compiles the C
sources of :data:`SOURCE_DIR` (the FMI-independent core ``wr_api.c`` and ``wr_state.c``, the
FMI layer ``wr_fmi2.c`` or, for FMI 3.0, ``wr_fmi3.c`` (:mod:`fmu_src.standalone_fmi3`), and
the model, ``wr_track.c`` or ``wr_vehicle.c``) with the native layer's FMI declaration header
into ``binaries/linux64/<id>.so`` (FMI 3.0: ``x86_64-linux``).  The FMU carries those sources in
``sources/`` with ``sources/buildDescription.xml`` (FMI 2.0: also listed in ``<SourceFiles>``),
so any host can rebuild it.  The variables (names, units, causality) are the Python FMUs'
(:mod:`wheelrail.model.fmu_variables`); a parameter that would need Python to recompute (v,
the track parameters, the track model) is fixed at its built value: Set* of another value
is Error, naming the parameter and saying to rebuild.

Supported: one or several contacts on the three tracks (the discrete one's ring travels as
resources/ring.bin: :mod:`fmu_src.standalone_discrete`), the chain and vehicle files, the three
contact laws, every irregularity (the corrugation, a measured profile and a random realisation,
tabulated at build time, and wheel flats); :func:`check_supported` refuses a vehicle FMU of
another tool (for it, Track.fmu alone: :func:`build_standalone_track`).
"""
from __future__ import annotations

import hashlib
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Mapping, Sequence

from wheelrail import __version__
from wheelrail.atomic import atomic_path
from wheelrail.cosim.component import InputMode
from wheelrail.errors import ScenarioError
from wheelrail.model.build_record import MODEL_DESCRIPTION, BuildRecord
from wheelrail.model.choices import FmiVersion, FmuKind, IrregularityKind, TrackModel
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.model.fmu_variables import (
    CALCULATED, OUTPUT, PARAMETER, Var, linear_vehicle_variables, track_variables, vehicle_variables,
)
from wheelrail.model.scenario import Scenario

from . import standalone_discrete as discrete
from . import standalone_fmi3 as fmi3
from .model_structure import complete_model_description
from .standalone_c_text import CVar, c_array, c_ints, c_number, c_table
from .standalone_compile import compile_sources

HERE = Path(__file__).resolve().parent
SOURCE_DIR = HERE / "standalone"
#: The FMI 2.0 declarations (the native layer's one header) and the FMI 3.0 ones, shipped in the FMUs' sources.
FMI2_HEADER, FMI3_HEADER = HERE / "native" / "fmi2_types.h", HERE / "native" / "fmi3_types.h"
COMMON_SOURCES = ("wr_fmu.h", "wr_instance.h", "wr_api.c", "wr_state.c")  # the FMI-independent core
FMI2_SOURCES = ("wr_fmi2.c",)  # the FMI 2.0 layer over it
MODEL_SOURCES = {"Track": ("wr_track.h", "wr_track.c", "wr_irregularity.c", "wr_profile.c", "wr_discrete.h",
                           "wr_discrete.c"),
                 "Vehicle": ("wr_vehicle.h", "wr_vehicle.c", "wr_contact.c")}
MODEL_SOURCES["WheelRail"] = (*MODEL_SOURCES["Track"], *MODEL_SOURCES["Vehicle"], "wr_coupled.c")
#: The model each FMU steps (wr_fmu.h).
MODEL_SYMBOL = {"Track": "wr_track_model", "Vehicle": "wr_vehicle_model", "WheelRail": "wr_coupled_model"}
#: Generated per build; the GUID file is left out of the content GUID (it holds it).
DATA_FILE, GUID_FILE = "wr_data.c", "wr_guid.c"
PLATFORM = "linux64"
#: The date of every zip entry (fixed: the same content, the same FMU file).
ENTRY_DATE = (2020, 1, 1, 0, 0, 0)

#: The accepted values of each String parameter, in the order the C code numbers them.
CHOICES: dict[str, tuple[str, ...]] = {
    "input_mode": ("sample", "step-end"),
    "hold": ("linear", "end"),
    "initial": ("rest", "static"),
    "track_model": ("quasi-static", "dynamic", "discrete"),
    "contact": ("permanent", "linear", "hertz"),
    "gravity": ("wheel", "each"),
    "profile_file": ("",),  # a build with a profile adds its file (track_choices)
    "psd": ("",),  # a build with a random irregularity adds its spectrum (track_choices)
    "rail_beam": ("timoshenko", "euler-bernoulli"),  # the discrete track's
    "track_file": ("",),
}
#: Track parameters that a rebuild must change (the receptance fits, alpha(0; v) and the
#: coupling matrix depend on them, or the irregularity tables): fmi2Set* of another value is
#: fmi2Error.  The offsets a[2..n] are BUILD too (:func:`track_table`).
TRACK_BUILD = ("E", "I", "rho", "K0", "c", "G_P", "H_P", "v", "track_model", "profile_file", "psd", "seed",
               "lambda_min", "lambda_max", "coupling_tol")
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


def _table(rows: Sequence[Var], values: Mapping[str, object], kind_of,  # noqa: ANN001
           choices: Mapping[str, tuple[str, ...]] = CHOICES) -> list[CVar]:
    table = []
    for var in rows:
        start = values.get(var.name, var.default) if var.causality != OUTPUT else None
        accepted = choices[var.name] if var.is_string else ()
        if var.is_string and start not in accepted:
            raise StandaloneUnsupported(f"parameter `{var.name}` = {start!r} is not yet supported by the standalone "
                                        "FMUs", key=var.key)
        table.append(CVar(var, kind_of(var.name) if var.causality == PARAMETER else _FREE, start, accepted))
    return table


def track_choices(scenario: Scenario, values: Mapping[str, object]) -> dict[str, tuple[str, ...]]:
    """The accepted String values of the Track.fmu of ``scenario``: :data:`CHOICES`, and the
    built profile file, spectrum and track file (their tables are compiled in: fixed at build time)."""
    out = dict(CHOICES)
    for name in ("profile_file", "psd", "track_file"):
        if values.get(name):
            out[name] = ("", str(values[name]))
    return out


def track_table(scenario: Scenario, input_mode: InputMode = InputMode.SAMPLE) -> list[CVar]:
    """Track.fmu's variables (the Python Track.fmu's), start values from ``scenario``."""
    def kind(name: str) -> str:
        if name in TRACK_BUILD or name.startswith("a[") or discrete.is_build_key(scenario, name):
            return _BUILD
        return _TUNABLE if name in TRACK_TUNABLE else _FREE

    values = track_parameters(scenario, input_mode)
    return _table(track_variables(scenario.n_contacts), values, kind, track_choices(scenario, values))


def vehicle_table(scenario: Scenario, input_mode: InputMode = InputMode.SAMPLE) -> list[CVar]:
    """Vehicle.fmu's variables (the Python Vehicle.fmu's: the chain's, or a vehicle file's),
    start values from ``scenario``."""
    def kind(name: str) -> str:
        return _TUNABLE if name.startswith(VEHICLE_TUNABLE_PREFIXES) or name in VEHICLE_TUNABLE else _FREE

    spec = scenario.vehicle.spec
    rows = vehicle_variables(scenario.n_masses) if spec is None else linear_vehicle_variables(spec.to_config())
    return _table(rows, vehicle_parameters(scenario, input_mode), kind)


def vehicle_data(scenario: Scenario) -> str:
    """The C of the vehicle: its DOFs and wheels; a vehicle file's M, K, C and loads G (with
    the g they were made with, 0 for explicit loads)."""
    spec = scenario.vehicle.spec
    n = scenario.n_masses
    out = [f"const int wr_vehicle_n = {n};\n", f"const int wr_vehicle_chain = {int(spec is None)};\n"]
    body = f"const int wr_vehicle_body = {scenario.body_dof()};\n"  # the DOF WheelRail.fmu's F_ext loads
    if spec is None:
        out += ["const int wr_vehicle_n_wheels = 1;\n", c_ints("wr_vehicle_wheels", [0])]
        out += [c_array(name, []) for name in ("wr_vehicle_M", "wr_vehicle_K", "wr_vehicle_C", "wr_vehicle_G")]
        out.append("const double wr_vehicle_g = 0.0;\n")
        return "".join(out) + body
    vehicle = spec.linear_vehicle()
    out += [f"const int wr_vehicle_n_wheels = {spec.n_contacts};\n", c_ints("wr_vehicle_wheels", spec.wheels)]
    for name, A in (("M", vehicle.M), ("K", vehicle.K), ("C", vehicle.C), ("G", vehicle.G)):
        out.append(c_array(f"wr_vehicle_{name}", A.ravel().tolist()))
    out.append(f"const double wr_vehicle_g = {c_number(spec.g if spec.gravity is not None else 0.0)};\n")
    return "".join(out) + body


# -- C data --------------------------------------------------------------------------------
def track_data(scenario: Scenario) -> str:
    """The C of the track's response: the contacts' offsets; the quasi-static compliance A
    (alpha(0; v) for one contact, the offset receptance matrix for several); or the dynamic
    fits' modes, every kept pair's poles with its weights mult r and source and receiver
    contact (:class:`track_model.multi_contact.DynamicMultiResponse`'s arrays)."""
    import numpy as np

    from wheelrail.model.assemble import track_setup

    setup = track_setup(scenario)
    response, n = setup.response, setup.n_contacts
    out = [f"const int wr_track_n = {n};\n", c_array("wr_track_trailing", setup.trailing)]
    poles = weights = np.zeros(0, complex)
    src = dst = np.zeros(0, int)
    if scenario.track.track_model == TrackModel.DYNAMIC and n == 1:
        fit = response.fit
        poles, weights = fit.poles, fit.mult * fit.residues
        src = dst = np.zeros(poles.size, int)
        A = np.zeros((1, 1))
    elif scenario.track.track_model == TrackModel.DYNAMIC:
        poles, weights, src, dst = response.poles, response.weights, response.src, response.dst
        A = np.zeros((n, n))
    elif scenario.track.track_model == TrackModel.DISCRETE:
        A = np.zeros((n, n))  # the ring's data: resources/ring.bin (discrete.discrete_data)
    else:
        A = np.array([[_alpha0(scenario)]]) if n == 1 else np.asarray(response.A)
    out.append(c_array("wr_track_A", A.ravel().tolist()) + discrete.discrete_data(scenario))
    out.append(f"const int wr_track_n_poles = {poles.size};\n")
    out.append(c_array("wr_track_poles", [x for p in poles for x in (p.real, p.imag)]))
    out.append(c_array("wr_track_weights", [x for w in weights for x in (w.real, w.imag)]))
    out.append(c_ints("wr_track_src", src.tolist()))
    out.append(c_ints("wr_track_dst", dst.tolist()))
    return "".join(out) + irregularity_data(scenario)


def irregularity_data(scenario: Scenario) -> str:
    """The C of the tabulated irregularities: a measured profile's samples; a random
    realisation's harmonics (f_j, phi_j, a_j), its cosine's Taylor coefficients and its grid
    (z_k, h z'_k: wheelrail.model.irregularities.random_profile), bit for bit the Python's."""
    from track_model import random_irregularity
    from wheelrail.model.irregularities import random_profile

    xs = zs = freq = turns = amp = coeffs = z = dz = ()
    start = end = step = 0.0
    if scenario.irregularity.kind == IrregularityKind.PROFILE:
        profile = scenario.irregularity.profile  # the samples the scenario read
        xs, zs = profile.x, profile.z
    if scenario.irregularity.psd:
        irr = scenario.irregularity
        grid = random_profile(irr.psd, irr.seed, irr.lambda_min, irr.lambda_max)
        source = grid.source  # its arrays as they are: the C evaluates the same operations on them
        freq, turns, amp = (getattr(source, name).tolist() for name in ("_freq", "_turns", "_amp"))
        coeffs = random_irregularity._COEFFS
        z, dz = grid._z.tolist(), grid._dz.tolist()
        start, end, step = grid.x_start, grid.x_end, grid.step
    out = [f"const int wr_profile_n = {len(xs)};\n", c_array("wr_profile_x", xs), c_array("wr_profile_z", zs),
           f"const int wr_random_n = {len(freq)};\n", c_array("wr_random_freq", freq),
           c_array("wr_random_turns", turns), c_array("wr_random_amp", amp),
           f"const int wr_random_n_coeffs = {len(coeffs)};\n", c_array("wr_random_coeffs", coeffs),
           f"const int wr_grid_n = {len(z)};\n", c_array("wr_grid_z", z), c_array("wr_grid_dz", dz)]
    out += [f"const double wr_grid_{name} = {c_number(x)};\n" for name, x in
            (("start", start), ("end", end), ("step", step))]
    return "".join(out)


def _alpha0(scenario: Scenario) -> float:
    from track_model.receptance import alpha0

    return alpha0(scenario.track.params, scenario.track.v)


# -- modelDescription.xml --------------------------------------------------------------------
def variability(row: CVar) -> str:
    """A row's FMI variability (both versions): tunable or fixed parameters, continuous Reals."""
    if row.var.causality == PARAMETER:
        return "tunable" if row.kind == _TUNABLE else "fixed"
    return "fixed" if row.var.causality == CALCULATED else "continuous" if row.fmi_type == "Real" else "discrete"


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
                 "causality": var.causality, "variability": variability(row)}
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


def _write_fmu(fmu: str, dest: Path, table: Sequence[CVar], data: str, scenario: Scenario, description: str,
               record: BuildRecord, fmi_version: FmiVersion | str = FmiVersion.FMI2) -> Path:
    v3 = FmiVersion(str(getattr(fmi_version, "value", fmi_version))) == FmiVersion.FMI3
    header = FMI3_HEADER if v3 else FMI2_HEADER
    sources = {name: (SOURCE_DIR / name).read_bytes()
               for name in (*COMMON_SOURCES, *(fmi3.API_SOURCES if v3 else FMI2_SOURCES), *MODEL_SOURCES[fmu])}
    sources[header.name] = header.read_bytes()
    sources[DATA_FILE] = ("/* Generated by fmu_src/standalone_build.py: the variable table and the model's data. */\n"
                          '#include "wr_fmu.h"\n\n' + c_table(table) + data
                          + (fmi3.c_data(table, scenario) if v3 else "")
                          + f"const WrModel *const wr_fmu_model = &{MODEL_SYMBOL[fmu]};\n").encode()
    names = sorted([*sources, GUID_FILE])
    record = replace(record, source=hashlib.sha256(b"".join(sources[n] for n in sorted(sources))).hexdigest()[:16],
                     version=__version__, kind=FmuKind.STANDALONE.value, fmi=f"{3 if v3 else 2}.0")
    if v3:
        md = fmi3.model_description(fmu, table, scenario, description, record, variability)
    else:
        root = _model_description(fmu, table, scenario, names, description)
        md = complete_model_description(ET.tostring(root, encoding="UTF-8", xml_declaration=True),
                                        [row.var for row in table], record)
    guid = _guid(md, sources)
    root = ET.fromstring(md)
    root.set("instantiationToken" if v3 else "guid", guid)
    md = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    sources[GUID_FILE] = f'#include "wr_fmu.h"\n\nconst char wr_guid[] = "{guid}";\n'.encode()
    platform = fmi3.PLATFORM if v3 else PLATFORM
    with tempfile.TemporaryDirectory(prefix="wheelrail_standalone_") as tmp:
        src = Path(tmp, "sources")
        src.mkdir()
        for name, content in sources.items():
            (src / name).write_bytes(content)
        binary = compile_sources(src, Path(tmp, f"{fmu}.so"))
        entries = [(MODEL_DESCRIPTION, md), (f"binaries/{platform}/{fmu}.so", binary.read_bytes())]
        entries += [(f"sources/{name}", sources[name]) for name in sorted(sources)]
        entries += [(f"resources/{name}", data) for name, data in (discrete.resources(scenario) if fmu != "Vehicle"
                                                                     else {}).items()]
        entries.append(("sources/buildDescription.xml", fmi3.build_description(fmu, names)))
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(dest) as target, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
            for name, content in entries:
                info = zipfile.ZipInfo(name, ENTRY_DATE)
                info.compress_type = zipfile.ZIP_STORED if name.startswith("resources/") else zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, content)
    return dest


def build_standalone_track(scenario: Scenario, dest: str | Path, fmi_version: FmiVersion | str = "2") -> Path:
    """Write the standalone Track.fmu of ``scenario`` (file ``dest``; any scenario, one with
    another tool's vehicle FMU too), FMI ``fmi_version`` ("2" | "3", or the FmiVersion)."""
    what = "dynamic (pole-residue realisation of the moving Green's function)" \
        if scenario.track.track_model == TrackModel.DYNAMIC else "quasi-static (Eq. 5, w0 = alpha(0; v) P)"
    n = scenario.n_contacts
    wheels = "the wheel" if n == 1 else (f"{n} wheels a[i] m behind wheel 1 (fixed at build time), coupled "
                                         "through the rail")
    rail, what = discrete.rail_words(scenario) or ("the rail on a Pasternak-Winkler foundation", what)
    description = (f"Standalone C Track.fmu (no Python at run time): {rail} "
                   f"under the moving contact force(s) of {wheels}, {what}, v = {scenario.track.v:g} m/s "
                   "fixed at build time, with the corrugation of Eq. 18 and the wheel flats under the wheels. "
                   "Input P [N]; outputs w0, z, u_rail = w0 + z [m] (several contacts: P[i], w0[i], z[i], "
                   "u_rail[i]). input_mode \"sample\" (standard FMI, direct feedthrough) or \"step-end\".")
    return _write_fmu("Track", Path(dest), track_table(scenario), track_data(scenario), scenario, description,
                      BuildRecord("Track", contacts=n), fmi_version)


def build_standalone_vehicle(scenario: Scenario, dest: str | Path, fmi_version: FmiVersion | str = "2") -> Path:
    """Write the standalone Vehicle.fmu of ``scenario`` (file ``dest``), FMI ``fmi_version``."""
    check_supported(scenario)
    n, spec = scenario.n_masses, scenario.vehicle.spec
    what = (f"a chain of {n} masses (mass 1 = wheel); m, k, c, C_H and k_c are tunable" if spec is None else
            f"the vehicle file {spec.name!r} ({n} DOFs, {spec.n_contacts} wheel(s) in contact, its M, K, C "
            "compiled in); C_H and k_c are tunable")
    description = (f"Standalone C Vehicle.fmu (no Python at run time): {what}; integrated with Newmark's "
                   "average-acceleration rule, the contact forces implicit at the step end; contact permanent, "
                   "linear or Hertz with loss of contact. Input(s) u_rail [m]; outputs P [N], w[1..n] [m]. "
                   "input_mode \"sample\" or \"step-end\".")
    return _write_fmu("Vehicle", Path(dest), vehicle_table(scenario), vehicle_data(scenario),
                      scenario, description, BuildRecord.vehicle_of(scenario), fmi_version)


def build_standalone_fmus(scenario: Scenario, out_dir: str | Path,
                          fmi_version: FmiVersion | str = "2") -> tuple[Path, ...]:
    """Write ``out_dir``/Track.fmu and ``out_dir``/Vehicle.fmu, standalone, FMI ``fmi_version``,
    for ``scenario``; Track.fmu alone for a scenario with another tool's vehicle FMU (``vehicle_fmu``)."""
    out = Path(out_dir)
    track = build_standalone_track(scenario, out / "Track.fmu", fmi_version)
    if scenario.vehicle.vehicle_fmu:
        return (track,)
    return track, build_standalone_vehicle(scenario, out / "Vehicle.fmu", fmi_version)
