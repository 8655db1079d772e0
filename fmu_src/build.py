"""Build Track.fmu and Vehicle.fmu with pythonfmu.

    python -m fmu_src.build --out DIR [--masses N]

Each FMU carries in its resources the slave script, the packages it imports
(cosim_component, track_model, vehicle_model and the runtime part of fmu_src) and
pythonfmu itself, so a host needs only a Python with numpy and scipy.  The Vehicle FMU also
carries a small JSON config with N.  After pythonfmu has written the FMU, its
modelDescription.xml is completed with units and a truthful ModelStructure
(:mod:`fmu_src.model_structure`).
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
from typing import Sequence

from pythonfmu import FmuBuilder

from .model_structure import complete_model_description
from .variables import TRACK_VARIABLES, VEHICLE_CONFIG, Var, vehicle_variables

log = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: Physics packages the slaves import, shipped whole.
PACKAGES = ("cosim_component", "track_model", "vehicle_model")
#: The part of fmu_src the slaves import at run time (not the builder).
RUNTIME_MODULES = ("__init__.py", "variables.py", "component_slave.py")
TRACK_SCRIPT = HERE / "wheelrail_track_slave.py"
VEHICLE_SCRIPT = HERE / "wheelrail_vehicle_slave.py"
#: FMU options: the slaves save and restore their full state, serialisable with pickle.
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def build_fmus(out_dir: str | Path, n_masses: int = 3) -> tuple[Path, Path]:
    """Write ``out_dir``/Track.fmu and ``out_dir``/Vehicle.fmu (a chain of ``n_masses``)."""
    vehicle_table = vehicle_variables(n_masses)  # validates n_masses first
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    track = _build(TRACK_SCRIPT, out / "Track.fmu", TRACK_VARIABLES, {})
    vehicle = _build(VEHICLE_SCRIPT, out / "Vehicle.fmu", vehicle_table, {VEHICLE_CONFIG: {"n_masses": n_masses}})
    return track, vehicle


def _build(script: Path, dest: Path, table: Sequence[Var], configs: dict[str, dict]) -> Path:
    with tempfile.TemporaryDirectory(prefix="wheelrail_fmu_") as tmp:
        stage = Path(tmp)
        staged_script = stage / script.name
        shutil.copy2(script, staged_script)
        runtime = stage / "fmu_src"
        runtime.mkdir()
        for name in RUNTIME_MODULES:
            shutil.copy2(HERE / name, runtime / name)
        files = [ROOT / pkg for pkg in PACKAGES] + [runtime]
        for name, content in configs.items():
            (stage / name).write_text(json.dumps(content))
            files.append(stage / name)
        try:
            built = FmuBuilder.build_FMU(staged_script, dest=dest, project_files=files, **OPTIONS)
        finally:
            _forget(stage, script.stem)
    _rewrite_model_description(Path(built), table)
    log.info("built %s", built)
    return Path(built)


def _forget(stage: Path, module: str) -> None:
    """Undo what pythonfmu's builder leaves in this process: the staging folder on
    sys.path and the slave module imported from it."""
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    sys.modules.pop(module, None)


def _rewrite_model_description(fmu: Path, table: Sequence[Var]) -> None:
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, table)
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
