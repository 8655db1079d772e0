"""Build Track.fmu and Vehicle.fmu, a Vehicle.fmu of a general linear vehicle, or the
coupled-system WheelRail.fmu, with pythonfmu.

    python -m fmu_src.build --out DIR [--masses N]

Each FMU carries in its resources the slave script, the packages it imports
(cosim_component, track_model, vehicle_model and the runtime part of fmu_src) and
pythonfmu itself, so a host needs only a Python with numpy and scipy.  The Vehicle FMU also
carries a small JSON config: N, or the general vehicle's matrices.  WheelRail.fmu also
carries the fmpy-free part of the wheelrail package (:data:`WHEELRAIL_RUNTIME`) and its
scenario.  After pythonfmu has written the FMU, its modelDescription.xml is completed with
units and a truthful ModelStructure (:mod:`fmu_src.model_structure`).
"""
from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from pythonfmu import FmuBuilder

from .model_structure import complete_model_description
from .variables import LINEAR_CONFIG, TRACK_VARIABLES, VEHICLE_CONFIG, Var, linear_vehicle_variables, vehicle_variables

if TYPE_CHECKING:
    from wheelrail.scenario import Scenario

log = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: Physics packages the slaves import, shipped whole.
PACKAGES = ("cosim_component", "track_model", "vehicle_model")
#: The part of fmu_src the slaves import at run time (not the builder).
RUNTIME_MODULES = ("__init__.py", "variables.py", "component_slave.py")
#: The module each slave imports first (see its docstring), shipped at the resources' top.
BOOTSTRAP = "wheelrail_fmu_bootstrap.py"
TRACK_SCRIPT = HERE / "wheelrail_track_slave.py"
VEHICLE_SCRIPT = HERE / "wheelrail_vehicle_slave.py"
COUPLED_SCRIPT = HERE / "wheelrail_coupled_slave.py"
#: WheelRail.fmu's part of fmu_src, and of wheelrail: what runs the master, without fmpy.
COUPLED_RUNTIME_MODULES = RUNTIME_MODULES + ("coupled_variables.py",)
WHEELRAIL_RUNTIME = ("__init__.py", "scenario.py", "runner.py", "master.py", "subsystem.py",
                     "coupled.py", "vehicle_file.py", "coupling")
#: Name of the vehicle file inside WheelRail.fmu's resources.
COUPLED_VEHICLE_FILE = "wheelrail_coupled_vehicle.toml"
#: FMU options: the slaves save and restore their full state, serialisable with pickle.
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def build_fmus(
    out_dir: str | Path, n_masses: int = 3, vehicle: Mapping[str, Any] | None = None
) -> tuple[Path, Path]:
    """Write ``out_dir``/Track.fmu and ``out_dir``/Vehicle.fmu: a chain of ``n_masses``, or
    the general linear ``vehicle`` (wheelrail.vehicle_file.VehicleSpec.to_config data)."""
    vehicle_table = vehicle_variables(n_masses)  # validates n_masses first
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    track = _build(TRACK_SCRIPT, out / "Track.fmu", TRACK_VARIABLES, {})
    if vehicle is None:
        built = _build(VEHICLE_SCRIPT, out / "Vehicle.fmu", vehicle_table, {VEHICLE_CONFIG: {"n_masses": n_masses}})
    else:
        built = build_vehicle_fmu(vehicle, out / "Vehicle.fmu")
    return track, built


def build_vehicle_fmu(vehicle: Mapping[str, Any], dest: str | Path) -> Path:
    """Write a Vehicle FMU (file ``dest``) of a general linear vehicle: the chain's interface,
    its matrices in the resources (see :func:`fmu_src.variables.linear_vehicle_variables`)."""
    table = linear_vehicle_variables(vehicle)
    what = f"{vehicle['name']}: {vehicle['description']}" if vehicle["description"] else vehicle["name"]
    description = (
        f"General linear vehicle M x'' + C x' + K x = G - e_w P ({what}); {len(vehicle['dofs'])} "
        f"degrees of freedom ({', '.join(vehicle['dofs'])}), wheel in contact: "
        f"{vehicle['dofs'][vehicle['wheel']]} (w[{vehicle['wheel'] + 1}]); matrices in the resources "
        f"({VEHICLE_CONFIG}). Integrated with Newmark's average-acceleration rule, the contact force "
        "implicit at the step end; contact permanent, linear or Hertz with loss of contact. "
        "Input u_rail [m]; outputs P [N], w[1..N] [m]. Input over a step (parameter input_mode): "
        '"sample" (default, standard FMI): the value set at t is the value at t, outputs read after '
        'setting it follow it (direct feedthrough); "step-end": the value set before doStep(t, h) '
        "is the value at t + h, for masters that iterate whole steps with rollback."
    )
    return _build(VEHICLE_SCRIPT, Path(dest), table, {VEHICLE_CONFIG: {LINEAR_CONFIG: dict(vehicle)}},
                  description=description)


def build_coupled_fmu(scenario: "Scenario", out_dir: str | Path) -> Path:
    """Write ``out_dir``/WheelRail.fmu: ``scenario``'s track and vehicle coupled inside one
    FMU by wheelrail's master, the scenario's values as parameter defaults."""
    from .coupled_variables import COUPLED_CONFIG, coupled_variables

    table = coupled_variables(scenario)
    data = scenario.to_dict()
    if data["profile_file"]:
        data["profile_file"] = str(Path(data["profile_file"]).resolve())
    extra: dict[str, Path] = {}
    if scenario.vehicle_file:
        from wheelrail.vehicle_file import resolve_vehicle_path

        extra[COUPLED_VEHICLE_FILE] = resolve_vehicle_path(scenario.vehicle_file)
    data["vehicle_file"] = ""
    config = {"scenario": data, "vehicle_file": COUPLED_VEHICLE_FILE if extra else None}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return _build(COUPLED_SCRIPT, out / "WheelRail.fmu", table, {COUPLED_CONFIG: config},
                  runtime=COUPLED_RUNTIME_MODULES, extra=extra, wheelrail=True)


def _build(
    script: Path,
    dest: Path,
    table: Sequence[Var],
    configs: dict[str, dict],
    runtime: Sequence[str] = RUNTIME_MODULES,
    extra: Mapping[str, Path] | None = None,
    wheelrail: bool = False,
    description: str | None = None,
) -> Path:
    """Stage the script, the packages, ``runtime`` modules of fmu_src, the JSON ``configs``,
    ``extra`` files (name in resources -> source) and, with ``wheelrail``, the package's
    :data:`WHEELRAIL_RUNTIME`; build with pythonfmu; complete the modelDescription."""
    with tempfile.TemporaryDirectory(prefix="wheelrail_fmu_") as tmp:
        stage = Path(tmp)
        staged_script = stage / script.name
        shutil.copy2(script, staged_script)
        files = [ROOT / pkg for pkg in PACKAGES] + [_stage_modules(stage / "fmu_src", HERE, runtime)]
        # the bootstrap sits beside the script: pythonfmu imports the script at build time too,
        # and it lands at the top of the resources
        shutil.copy2(HERE / BOOTSTRAP, stage / BOOTSTRAP)
        files.append(stage / BOOTSTRAP)
        if wheelrail:
            files.append(_stage_modules(stage / "wheelrail", ROOT / "wheelrail", WHEELRAIL_RUNTIME))
        for name, content in configs.items():
            (stage / name).write_text(json.dumps(content))
            files.append(stage / name)
        for name, source in (extra or {}).items():
            shutil.copy2(source, stage / name)
            files.append(stage / name)
        try:
            built = FmuBuilder.build_FMU(staged_script, dest=dest, project_files=files, **OPTIONS)
        finally:
            _forget(stage, script.stem)
            _forget(stage, Path(BOOTSTRAP).stem)
    _rewrite_model_description(Path(built), table, description)
    log.info("built %s", built)
    return Path(built)


def _stage_modules(folder: Path, source: Path, names: Sequence[str]) -> Path:
    """Copy the modules (and subpackages) ``names`` of package ``source`` into ``folder``."""
    folder.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in names:
        if (source / name).is_dir():
            shutil.copytree(source / name, folder / name, ignore=ignore)
        else:
            shutil.copy2(source / name, folder / name)
    return folder


def _forget(stage: Path, module: str) -> None:
    """Undo what pythonfmu's builder leaves in this process: the staging folder on
    sys.path and the slave module imported from it."""
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    sys.modules.pop(module, None)


def _rewrite_model_description(fmu: Path, table: Sequence[Var], description: str | None = None) -> None:
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, table, description)
            dst.writestr(item, data)
    tmp.replace(fmu)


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
