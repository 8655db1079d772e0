"""Memory and call overhead of the FMU binary, pythonfmu 0.7's versus fmu_src/native's.

    python bench/native_overhead.py [--cycles 100] [--calls 2000] [--kinds Track,Vehicle,WheelRail] [--json F]

Builds the FMUs as bench/valgrind_exit.py does (both binaries), then per FMU and binary, in a
fresh fmpy process each:

* **memory**: RSS growth over ``--cycles`` cycles of fmi2Instantiate, setup, initialisation,
  10 doSteps, fmi2Terminate, fmi2FreeInstance on one loaded library, after 10 warm-up cycles;
* **call**: the time of one communication point as a master makes it -- fmi2SetReal of the
  input, fmi2DoStep, fmi2GetReal of the Real outputs -- over ``--calls`` points of one
  instance, best of 3 repeats, in microseconds.

The child prints its result before it exits (pythonfmu's binary may crash at exit: see
bench/stress_exit.py); wall times on a shared machine move by +-10 %.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from valgrind_exit import BINARIES, KINDS, build  # noqa: E402

WARM_UP = 10


def rss() -> int:
    """Resident set size of this process [B]."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def child(unzipped: str, cycles: int, calls: int) -> dict[str, float]:
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(unzipped)
    inp = next(v for v in md.modelVariables if v.causality == "input")
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    h = float(md.defaultExperiment.stepSize)
    u = float(inp.start or 0.0)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="overhead")

    def cycle() -> None:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(10):
            fmu.setReal([inp.valueReference], [u])
            fmu.doStep(k * h, h)
        fmu.terminate()
        fmu.freeInstance()

    for _ in range(WARM_UP):
        cycle()
    before = rss()
    for _ in range(cycles):
        cycle()
    growth = rss() - before

    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    best, k = float("inf"), 0
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            fmu.setReal([inp.valueReference], [u])
            fmu.doStep(k * h, h)
            fmu.getReal(outs)
            k += 1
        best = min(best, (time.perf_counter() - start) / calls)
    fmu.terminate()
    fmu.freeInstance()
    return {"rss_growth_mb": growth / 1e6, "call_us": best * 1e6}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=100, help="instantiate/free cycles (default 100)")
    parser.add_argument("--calls", type=int, default=2000, help="communication points timed (default 2000)")
    parser.add_argument("--kinds", default=",".join(KINDS), help="FMUs (default Track,Vehicle,WheelRail)")
    parser.add_argument("--fmus", type=Path, help="folder to build into and keep (default: a temporary one)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.cycles, args.calls)), flush=True)
        return 0
    with tempfile.TemporaryDirectory(prefix="native_overhead_") as tmp:
        unzipped = build(args.fmus or Path(tmp), args.kinds.split(","))
        print(f"{'FMU':10} {'binary':10} {'RSS growth [MB]':>16} {'set+doStep+get [us]':>20}", flush=True)
        rows = []
        for kind in args.kinds.split(","):
            for binary in BINARIES:
                proc = subprocess.run([sys.executable, __file__, "--child", str(unzipped[binary][kind]),
                                       "--cycles", str(args.cycles), "--calls", str(args.calls)],
                                      capture_output=True, text=True, timeout=1800)
                lines = proc.stdout.strip().splitlines()
                if not lines:
                    print(f"{kind:10} {binary:10} failed (exit {proc.returncode}): {proc.stderr[-300:]}", flush=True)
                    continue
                result = json.loads(lines[-1])
                rows.append({"fmu": kind, "binary": binary, "exit": proc.returncode, **result})
                print(f"{kind:10} {binary:10} {result['rss_growth_mb']:16.2f} {result['call_us']:20.1f}", flush=True)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
