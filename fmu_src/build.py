"""Build Track.fmu and Vehicle.fmu, a Vehicle.fmu of a general linear vehicle, or the
coupled-system WheelRail.fmu, with pythonfmu.

    python -m fmu_src.build --out DIR [--masses N]

Each FMU carries in its resources the slave script and the packages of every layer the
slaves import -- the physics (track_model, vehicle_model), wheelrail's foundation, its
co-simulation core and its model (:data:`SHIPPED`), and fmu_src itself -- plus pythonfmu,
so a host needs only a Python with numpy and scipy.  The Vehicle FMU also carries a small
JSON config: N, or the general vehicle's matrices; the Track FMU of several contacts their
number; WheelRail.fmu its scenario.  After pythonfmu has written the FMU, one pass over it
writes the finished FMU (:func:`_finish`): its modelDescription.xml completed with units, a
truthful ModelStructure and the build record (:mod:`fmu_src.model_structure`), pythonfmu's
native library replaced by wheelrail's own (:mod:`fmu_src.native`: no exit-time crash,
truthful statuses; pythonfmu's stays, with a warning, where no C compiler exists), and a GUID
derived from the content (the same sources and scenario give the same GUID).  The finished
file replaces the target atomically (a killed build leaves no partial FMU).
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import hashlib
import json
import logging
import shutil
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

from pythonfmu import FmuBuilder

from wheelrail import __version__
from wheelrail.atomic import atomic_path, remove_stale
from wheelrail.files import shipped_or_given
from wheelrail.model.build_record import CHAIN, FILE, MODEL_DESCRIPTION, BuildRecord
from wheelrail.model.fmu_variables import (
    LINEAR_CONFIG, TRACK_CONFIG, VEHICLE_CONFIG, Var, linear_vehicle_variables, track_variables, vehicle_variables,
)
from wheelrail.model.scenario import Scenario
from wheelrail.model.vehicle_file import VEHICLES_DIR, VehicleSpec

from .model_structure import complete_model_description
from .native.compile import guid_entry, native_binary

log = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: What every FMU ships, relative to the project root: whole packages, and of wheelrail the
#: layers below fmu_src (foundation, co-simulation core, model).  tests/test_layers.py checks
#: that the slaves import nothing outside them.
SHIPPED = ("track_model", "vehicle_model", "fmu_src", "wheelrail/__init__.py", "wheelrail/errors.py",
           "wheelrail/choices.py", "wheelrail/atomic.py", "wheelrail/files.py", "wheelrail/cosim", "wheelrail/model")
#: The module each slave imports first (see its docstring), shipped at the resources' top.
BOOTSTRAP = "wheelrail_fmu_bootstrap.py"
TRACK_SCRIPT = HERE / "wheelrail_track_slave.py"
VEHICLE_SCRIPT = HERE / "wheelrail_vehicle_slave.py"
COUPLED_SCRIPT = HERE / "wheelrail_coupled_slave.py"
#: Name of the vehicle file inside WheelRail.fmu's resources.
COUPLED_VEHICLE_FILE = "wheelrail_coupled_vehicle.toml"
#: FMU options: the slaves save and restore their full state, serialisable with pickle.
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc")


def source_digest() -> str:
    """Hash of the sources every FMU carries, so cached builds follow code changes; computed
    once per process (a sweep asks for it per case)."""
    return _digest(ROOT, SHIPPED)


@functools.cache
def _digest(root: Path, shipped: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for entry in shipped:
        path = root / entry
        for f in sorted(path.rglob("*")) if path.is_dir() else [path]:
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def build_track_fmu(dest: str | Path, n_contacts: int = 1) -> Path:
    """Write Track.fmu (file ``dest``) for ``n_contacts`` wheels."""
    table = track_variables(n_contacts)  # validates n_contacts first
    configs = {TRACK_CONFIG: {"contacts": n_contacts}} if n_contacts > 1 else {}
    return _build(TRACK_SCRIPT, Path(dest), table, configs, BuildRecord("Track", contacts=n_contacts))


def build_chain_vehicle_fmu(n_masses: int, dest: str | Path) -> Path:
    """Write a Vehicle FMU (file ``dest``) of the paper's chain of ``n_masses`` masses."""
    table = vehicle_variables(n_masses)  # validates n_masses first
    record = BuildRecord("Vehicle", CHAIN, n_masses)
    return _build(VEHICLE_SCRIPT, Path(dest), table, {VEHICLE_CONFIG: {"n_masses": n_masses}}, record)


def build_vehicle_fmu(spec: VehicleSpec, dest: str | Path) -> Path:
    """Write a Vehicle FMU (file ``dest``) of a general linear vehicle: the chain's interface,
    its matrices in the resources (see :func:`wheelrail.model.fmu_variables.linear_vehicle_variables`)."""
    vehicle = spec.to_config()
    table = linear_vehicle_variables(vehicle)
    what = f"{spec.name}: {spec.description}" if spec.description else spec.name
    description = (
        f"General linear vehicle M x'' + C x' + K x = G - e_w P ({what}); {spec.n} "
        f"degrees of freedom ({', '.join(spec.dofs)}), wheel in contact: "
        f"{spec.dofs[spec.wheel]} (w[{spec.wheel + 1}]); matrices in the resources "
        f"({VEHICLE_CONFIG}). Integrated with Newmark's average-acceleration rule, the contact force "
        "implicit at the step end; contact permanent, linear or Hertz with loss of contact. "
        "Input u_rail [m]; outputs P [N], w[1..N] [m]. Input over a step (parameter input_mode): "
        '"sample" (default, standard FMI): the value set at t is the value at t, outputs read after '
        'setting it follow it (direct feedthrough); "step-end": the value set before doStep(t, h) '
        "is the value at t + h, for masters that iterate whole steps with rollback."
    )
    record = BuildRecord("Vehicle", FILE, spec.n, spec.digest(), contacts=spec.n_contacts)
    return _build(VEHICLE_SCRIPT, Path(dest), table, {VEHICLE_CONFIG: {LINEAR_CONFIG: vehicle}}, record,
                  description=description)


def build_fmus(out_dir: str | Path, n_masses: int = 3, vehicle: VehicleSpec | None = None) -> tuple[Path, Path]:
    """Write ``out_dir``/Track.fmu and ``out_dir``/Vehicle.fmu: a chain of ``n_masses``, or
    the general linear ``vehicle`` (a :class:`~wheelrail.model.vehicle_file.VehicleSpec`),
    the Track.fmu with as many contacts as the vehicle has wheels."""
    if vehicle is None:
        vehicle_variables(n_masses)  # refuse a bad N before building anything
    out = Path(out_dir)
    track = build_track_fmu(out / "Track.fmu", 1 if vehicle is None else vehicle.n_contacts)
    if vehicle is None:
        return track, build_chain_vehicle_fmu(n_masses, out / "Vehicle.fmu")
    return track, build_vehicle_fmu(vehicle, out / "Vehicle.fmu")


def build_scenario_fmus(scenario: Scenario, out_dir: str | Path) -> tuple[Path, Path]:
    """Track.fmu and the Vehicle.fmu that ``scenario`` needs (its chain or its vehicle file)."""
    return build_fmus(out_dir, scenario.n_masses, scenario.vehicle.spec)


def build_coupled_fmu(scenario: Scenario, out_dir: str | Path) -> Path:
    """Write ``out_dir``/WheelRail.fmu: ``scenario``'s track and vehicle coupled inside one
    FMU by wheelrail's master, the scenario's values as parameter defaults."""
    from wheelrail.model.coupled_variables import COUPLED_CONFIG, coupled_variables

    table = coupled_variables(scenario)
    data = scenario.to_dict()
    if data["profile_file"]:
        data["profile_file"] = str(Path(data["profile_file"]).resolve())
    extra: dict[str, Path] = {}
    if scenario.vehicle.vehicle_file:
        extra[COUPLED_VEHICLE_FILE] = shipped_or_given(scenario.vehicle.vehicle_file, VEHICLES_DIR)  # read already
    data["vehicle_file"] = ""
    config = {"scenario": data, "vehicle_file": COUPLED_VEHICLE_FILE if extra else None}
    vehicle = BuildRecord.vehicle_of(scenario)
    record = BuildRecord("WheelRail", vehicle.vehicle, vehicle.n_dofs, vehicle.vehicle_digest,
                         contacts=scenario.n_contacts)
    return _build(COUPLED_SCRIPT, Path(out_dir) / "WheelRail.fmu", table, {COUPLED_CONFIG: config}, record,
                  extra=extra)


def _stage(stage: Path, script: Path, configs: Mapping[str, Any], extra: Mapping[str, Path]) -> list[Path]:
    """Copy into ``stage`` the script, the bootstrap, the shipped packages, the JSON configs
    and the extra files; the paths pythonfmu's builder puts into the resources."""
    shutil.copy2(script, stage / script.name)
    # the bootstrap sits beside the script: pythonfmu imports the script at build time too,
    # and it lands at the top of the resources
    shutil.copy2(HERE / BOOTSTRAP, stage / BOOTSTRAP)
    files = [stage / BOOTSTRAP]
    wheelrail = stage / "wheelrail"
    wheelrail.mkdir()
    for entry in SHIPPED:
        source, target = ROOT / entry, stage / entry
        if source.is_dir():
            shutil.copytree(source, target, ignore=_IGNORE)
        else:
            shutil.copy2(source, target)
        if target.parent == stage:
            files.append(target)
    files.append(wheelrail)
    for name, content in configs.items():
        (stage / name).write_text(json.dumps(content))
        files.append(stage / name)
    for name, source in extra.items():
        shutil.copy2(source, stage / name)
        files.append(stage / name)
    return files


def _build(
    script: Path,
    dest: Path,
    table: Sequence[Var],
    configs: Mapping[str, Any],
    record: BuildRecord,
    extra: Mapping[str, Path] | None = None,
    description: str | None = None,
) -> Path:
    """Stage, build with pythonfmu into a temporary folder, then finish the FMU in one pass
    into ``dest``, atomically (:func:`_finish`)."""
    record = dataclasses.replace(record, source=source_digest(), version=__version__)
    with tempfile.TemporaryDirectory(prefix="wheelrail_fmu_") as tmp:
        stage, out = Path(tmp) / "stage", Path(tmp) / "out"
        stage.mkdir()
        files = _stage(stage, script, configs, extra or {})
        try:
            built = Path(FmuBuilder.build_FMU(stage / script.name, dest=out, project_files=files, **OPTIONS))
        finally:
            _forget(stage, script.stem)
            _forget(stage, Path(BOOTSTRAP).stem)
        remove_stale(dest.parent, (f".{dest.name}.*",))  # what a killed build of this file left
        with atomic_path(dest) as target:
            _finish(built, target, table, record, description)
    log.info("built %s", dest)
    return dest


def _forget(stage: Path, module: str) -> None:
    """Undo what pythonfmu's builder leaves in this process: the staging folder on
    sys.path and the slave module imported from it."""
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    sys.modules.pop(module, None)


def _finish(built: Path, target: Path, table: Sequence[Var], record: BuildRecord, description: str | None) -> None:
    """Write to ``target``, in one pass, the FMU ``built`` finished: its modelDescription
    completed (units, ModelStructure, build record; :mod:`fmu_src.model_structure`),
    pythonfmu's binary replaced by wheelrail's (:mod:`fmu_src.native`; pythonfmu's stays,
    with a warning, where none can be built), and a GUID derived from the content
    (:func:`content_guid`), so two builds of the same sources and scenario are the same FMU."""
    with zipfile.ZipFile(built) as src:
        entries = [(item, src.read(item.filename)) for item in src.infolist()]
    md = next(data for item, data in entries if item.filename == MODEL_DESCRIPTION)
    root = ET.fromstring(complete_model_description(md, table, record, description))
    binary = native_binary(root.find("CoSimulation").get("modelIdentifier"))
    if binary is not None:
        replaced = {info.filename for info, _ in binary}
        entries = [e for e in entries if e[0].filename not in replaced] + binary
    guid = content_guid(entries, root)
    root.set("guid", guid)
    md = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    entries = [(item, md if item.filename == MODEL_DESCRIPTION else data) for item, data in entries]
    if binary is not None:
        entries.append(guid_entry(guid))
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for item, data in entries:
            dst.writestr(item, data)


def content_guid(entries: Sequence[tuple[zipfile.ZipInfo, bytes]], root: ET.Element) -> str:
    """A GUID from an FMU's content: every entry's name and bytes, with the modelDescription
    ``root`` taken without its GUID and generation time (which pythonfmu draws anew per build)."""
    normal = copy.deepcopy(root)
    normal.attrib.pop("guid", None)
    normal.attrib.pop("generationDateAndTime", None)
    h = hashlib.sha256(ET.tostring(normal, encoding="UTF-8"))
    for item, data in sorted(entries, key=lambda e: e[0].filename):
        if item.filename != MODEL_DESCRIPTION:
            h.update(b"\0" + item.filename.encode() + b"\0")
            h.update(data)
    return str(uuid.UUID(bytes=h.digest()[:16], version=5))  # name-based layout, SHA-256 of the content


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fmu_src.build", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="folder for Track.fmu and Vehicle.fmu")
    parser.add_argument("--masses", type=int, default=3, help="number of vehicle masses N (default 3)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        paths = build_fmus(args.out, args.masses)
    except ValueError as exc:
        parser.error(str(exc))
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
