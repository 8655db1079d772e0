"""Invalid memory accesses through the FMU binary, pythonfmu 0.7's versus fmu_src/native's.

    python bench/valgrind_exit.py [--fmus DIR] [--hosts fmpy,c] [--kinds Track,Vehicle,WheelRail]

Builds Track.fmu, Vehicle.fmu (N = 3) and WheelRail.fmu (paper-fig8c) with the package's
builder (which installs the native binary), keeps one copy with the native binary and puts
pythonfmu 0.7's own export library back into another (tests/native_support.py's
``use_pythonfmu_binary``), and runs one life cycle of each (instantiate, setupExperiment,
enter/exitInitializationMode, setReal of the input, 10 doSteps, getReal, terminate,
freeInstance, normal process exit) under ``PYTHONMALLOC=malloc valgrind``, in an fmpy host (a
fresh Python process) and in the C host of tests/c_host/host.c (pythonfmu's binary needs
libpython in LD_PRELOAD there, ours does not).  Per case it prints the
invalid-read/invalid-write records whose stack runs through the FMU binary
(``.../binaries/linux64/*.so``; "any" also counts the stacks of the freeing and allocation),
all invalid records, the exit code and the wall time.

valgrind's own exit code says nothing here (CPython and the loader give records with no FMU
loaded): the counts through the binary are the measure (docs: notes/fmi.md).  Slow: a few
minutes per case; run it niced.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOST_SOURCE = ROOT / "tests" / "c_host" / "host.c"
KINDS = ("Track", "Vehicle", "WheelRail")
BINARIES = ("pythonfmu", "native")
#: Steps of the life cycle.
STEPS = 10


# -- the child: one fmpy life cycle ----------------------------------------------------
def lifecycle(unzipped: str) -> None:
    """One life cycle of the extracted FMU at ``unzipped`` through fmpy; raises on failure."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(unzipped)
    inp = next(v for v in md.modelVariables if v.causality == "input")
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    h = float(md.defaultExperiment.stepSize)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="exit")
    fmu.instantiate(loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(STEPS):
        fmu.setReal([inp.valueReference], [float(inp.start or 0.0)])
        fmu.doStep(k * h, h)
    values = fmu.getReal(outs)
    fmu.terminate()
    fmu.freeInstance()
    if not all(math.isfinite(v) for v in values):
        raise RuntimeError(f"non-finite output: {values}")


# -- building the FMUs --------------------------------------------------------------------
def build(folder: Path, kinds: Sequence[str] = KINDS) -> dict[str, dict[str, Path]]:
    """{binary: {kind: extracted FMU folder}} for both binaries, built into ``folder``."""
    sys.path.insert(0, str(ROOT))
    from fmpy import extract

    sys.path.insert(0, str(ROOT / "tests"))
    from native_support import use_pythonfmu_binary

    from fmu_src.build import build_coupled_fmu, build_fmus
    from fmu_src.native import install_native_library
    from wheelrail import builtin

    stock, native = folder / "pythonfmu", folder / "native"
    stock.mkdir(parents=True, exist_ok=True)
    native.mkdir(parents=True, exist_ok=True)
    if {"Track", "Vehicle"} & set(kinds):
        build_fmus(stock, 3)
    if "WheelRail" in kinds:
        build_coupled_fmu(builtin("paper-fig8c"), stock)
    out: dict[str, dict[str, Path]] = {b: {} for b in BINARIES}
    for kind in kinds:
        shutil.copy2(stock / f"{kind}.fmu", native / f"{kind}.fmu")
        if not install_native_library(native / f"{kind}.fmu"):
            raise SystemExit("the native library cannot be built here")
        use_pythonfmu_binary(stock / f"{kind}.fmu")  # the builder installed ours there too
        for binary, src in (("pythonfmu", stock), ("native", native)):
            out[binary][kind] = Path(extract(str(src / f"{kind}.fmu"), unzipdir=str(src / kind)))
    return out


# -- the C host -----------------------------------------------------------------------------
def compile_host(folder: Path) -> Path:
    """The C host, with the native layer's warning flags (errors)."""
    sys.path.insert(0, str(ROOT))
    from fmu_src.native.compile import WARNING_FLAGS

    exe = folder / "host"
    gcc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([gcc, "-std=c99", *WARNING_FLAGS, "-O1", "-g", "-o", str(exe), str(HOST_SOURCE),
                    "-ldl", "-lpthread"], check=True)
    return exe


def c_host_command(host: Path, unzipped: Path, work: Path) -> list[str]:
    """The C host running the life cycle on the extracted FMU (no parameters set)."""
    from fmpy import read_model_description

    md = read_model_description(str(unzipped))
    ident = md.coSimulation.modelIdentifier
    inp = next(v for v in md.modelVariables if v.causality == "input")
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    (work / "inputs.txt").write_text("\n".join([repr(float(inp.start or 0.0))] * STEPS) + "\n")
    return [str(host), str(unzipped / "binaries" / "linux64" / f"{ident}.so"), ident, md.guid,
            (unzipped / "resources").as_uri(), md.defaultExperiment.stepSize, str(STEPS), str(inp.valueReference),
            str(work / "inputs.txt"), str(work / "outputs.txt"), ",".join(outs[:8])]


def host_environment(binary: str, host: str) -> dict[str, str]:
    """pythonfmu's binary in a C host needs libpython preloaded and PYTHONHOME/PYTHONPATH;
    ours finds both itself."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONMALLOC"] = "malloc"  # valgrind sees every allocation
    if host == "c" and binary == "pythonfmu":
        import numpy
        import scipy

        env["LD_PRELOAD"] = str(Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")))
        env["PYTHONHOME"] = sys.base_prefix
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(str(Path(m.__file__).resolve().parents[1])
                                                          for m in (numpy, scipy)))
    return env


# -- valgrind -------------------------------------------------------------------------------
@dataclass
class Count:
    through_binary: int  # invalid read/write records whose access stack runs through the FMU
    through_binary_any: int  # ... counting the free/alloc stacks of the record too
    invalid: int  # all invalid read/write records
    returncode: int
    seconds: float


_PREFIX = re.compile(r"^==\d+== ?")


def count_records(log: str) -> tuple[int, int, int]:
    """(through the binary, through it in any stack, all) invalid read/write records.

    A record is a block of "==PID== text" lines ended by an empty one; its first stack is
    the access, the stacks after "Address ..." those of the freeing and allocation."""
    blocks: list[list[str]] = [[]]
    for line in log.splitlines():
        text = _PREFIX.sub("", line, count=1).strip()
        if text:
            blocks[-1].append(text)
        elif blocks[-1]:
            blocks.append([])
    through = through_any = invalid = 0
    for block in blocks:
        while block and re.fullmatch(r"Thread \d+:", block[0]):  # a record may start with its thread
            block = block[1:]
        if not block or not re.match(r"Invalid (read|write) of size", block[0]):
            continue
        invalid += 1
        cut = next((i for i, t in enumerate(block) if t.startswith("Address ")), len(block))
        hit_main = any("/binaries/linux64/" in t for t in block[:cut])
        through += hit_main
        through_any += hit_main or any("/binaries/linux64/" in t for t in block[cut:])
    return through, through_any, invalid


def run_valgrind(command: list[str], env: dict[str, str], log: Path, cwd: Path) -> Count:
    start = time.perf_counter()
    proc = subprocess.run(["valgrind", "--error-limit=no", "--num-callers=50", f"--log-file={log}", *command],
                          env=env, cwd=cwd, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-2000:])
    return Count(*count_records(log.read_text(errors="replace")), proc.returncode, seconds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", type=Path,
                        help="folder to build into and keep, with the valgrind logs (default: a temporary one)")
    parser.add_argument("--hosts", default="fmpy,c", help="comma-separated: fmpy, c (default both)")
    parser.add_argument("--kinds", default=",".join(KINDS), help="FMUs (default Track,Vehicle,WheelRail)")
    parser.add_argument("--binaries", default=",".join(BINARIES), help="pythonfmu, native (default both)")
    parser.add_argument("--json", type=Path, help="also write the counts here")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        lifecycle(args.child)
        return 0
    if not shutil.which("valgrind"):
        raise SystemExit("valgrind is not installed")

    with tempfile.TemporaryDirectory(prefix="valgrind_exit_") as tmp:
        folder = args.fmus or Path(tmp)
        unzipped = build(folder, args.kinds.split(","))
        host = compile_host(Path(tmp)) if "c" in args.hosts.split(",") else None
        rows = []
        print(f"{'host':5} {'FMU':10} {'binary':10} {'via .so':>8} {'any':>5} {'invalid':>8} {'exit':>5} "
              f"{'time [s]':>9}", flush=True)
        for host_name in args.hosts.split(","):
            for kind in args.kinds.split(","):
                for binary in args.binaries.split(","):
                    work = folder / "runs" / f"{host_name}-{kind}-{binary}"  # kept with --fmus
                    work.mkdir(parents=True, exist_ok=True)
                    target = unzipped[binary][kind]
                    if host_name == "fmpy":
                        command = [sys.executable, str(Path(__file__).resolve()), "--child", str(target)]
                    else:
                        command = c_host_command(host, target, work)
                    count = run_valgrind(command, host_environment(binary, host_name), work / "valgrind.log", work)
                    rows.append({"host": host_name, "fmu": kind, "binary": binary, **count.__dict__})
                    print(f"{host_name:5} {kind:10} {binary:10} {count.through_binary:8d} "
                          f"{count.through_binary_any:5d} {count.invalid:8d} {count.returncode:5d} "
                          f"{count.seconds:9.1f}", flush=True)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
