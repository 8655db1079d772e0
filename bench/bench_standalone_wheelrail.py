"""The standalone (C) WheelRail.fmu driven by a C host, no Python in the loop.

For paper-fig7c, paper-fig8c-dynamic and bogie-fig8c-dynamic: build the standalone
WheelRail.fmu (fmu_src.standalone_coupled), compile bench/c/time_host.c, and time 7500
communication steps of the scenario's step (one internal step each) from the start, best of
``--repeat`` runs in one process (fmi2Reset between them), the scenarios taken in turn
``--rounds`` times (a loaded machine's bursts hit each alike), the best kept.  Prints the wall
ms, the us per step, the track's modes, and the bogie's cost per step over the single wheel's
(paper-fig8c-dynamic), all measured in one run of this script.

    python bench/bench_standalone_wheelrail.py [--steps 7500] [--repeat 20] [--rounds 5]
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

from fmu_src.standalone_coupled import build_standalone_wheelrail
from wheelrail.io.scenario_files import builtin

HOST = Path(__file__).parent / "c" / "time_host.c"
SCENARIOS = ("paper-fig7c", "paper-fig8c-dynamic", "bogie-fig8c-dynamic")
SINGLE, MULTI = "paper-fig8c-dynamic", "bogie-fig8c-dynamic"


def _host(folder: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    exe = folder / "time_host"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe), str(HOST), "-ldl"],
                   check=True)
    return exe


def time_fmu(exe: Path, fmu: Path, folder: Path, step: float, steps: int, repeat: int) -> float:
    """Best wall ms of ``steps`` doSteps of ``step`` from the start."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    P = vr.get("P", vr.get("P[1]"))
    out = subprocess.run([str(exe), str(folder / "binaries" / "linux64" / "WheelRail.so"), "WheelRail", md.guid,
                          (folder / "resources").as_uri(), repr(step), str(steps), str(repeat), str(P)],
                         capture_output=True, text=True, check=True).stdout
    return float(out.split()[0].partition("=")[2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=7500)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_wr_") as tmp:
        root = Path(tmp)
        exe = _host(root)
        fmus = {name: build_standalone_wheelrail(builtin(name), root / name / "WheelRail.fmu") for name in SCENARIOS}
        best = {name: float("inf") for name in SCENARIOS}
        for _ in range(args.rounds):
            for name in SCENARIOS:
                ms = time_fmu(exe, fmus[name], root / name / "x", builtin(name).run.step, args.steps, args.repeat)
                best[name] = min(best[name], ms)
        per_step = {name: 1e3 * best[name] / args.steps for name in SCENARIOS}
        print(f"{'scenario':24s} {'step [s]':>9s} {'modes':>5s} {'steps':>6s} {'wall ms':>9s} {'us/step':>8s}")
        for name in SCENARIOS:
            print(f"{name:24s} {builtin(name).run.step:9.2e} {_modes(name):5d} {args.steps:6d} {best[name]:9.2f} "
                  f"{per_step[name]:8.2f}")
        print(f"{MULTI} / {SINGLE} per step: {per_step[MULTI] / per_step[SINGLE]:.2f}x")


def _modes(name: str) -> int:
    """The track's modes (poles) in the FMU's data (0: quasi-static)."""
    import re

    from fmu_src.standalone_build import track_data

    return int(re.search(r"wr_track_n_poles = (\d+)", track_data(builtin(name))).group(1))


if __name__ == "__main__":
    main()
