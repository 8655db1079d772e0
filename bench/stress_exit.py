"""Abnormal process exits of fmpy hosts, pythonfmu 0.7's binary versus fmu_src/native's.

    python bench/stress_exit.py [-n 200] [--jobs 2] [--fmus DIR] [--kinds Track,Vehicle,WheelRail]
    python bench/stress_exit.py --cli 200 [--jobs 2] [--tend 0.05]

Builds the FMUs as bench/valgrind_exit.py does, then runs ``n`` fresh Python processes per
FMU and binary, each one life cycle (instantiate ... freeInstance, normal exit; see
valgrind_exit.lifecycle), ``--jobs`` at a time, and reports per case the processes that did
not exit with code 0 (by code or signal) and the wall time.  A crash count is a weak
measure (it depends on load and memory layout); valgrind_exit.py is the reliable one.

``--cli N`` runs ``wheelrail run BUILTIN --backend fmu --fmus python`` N times instead, in fresh
processes, cycling through every built-in (the FMUs as the CLI builds and caches them, i.e.
wheelrail's binary; the first run of each built-in builds them), each shortened to
``--tend`` seconds (the exit is what is tested, not the run), and reports the runs that did
not exit 0 or did not leave a complete summary.json.
"""
from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from valgrind_exit import BINARIES, KINDS, build  # noqa: E402

VALGRIND_EXIT = Path(__file__).resolve().parent / "valgrind_exit.py"


def describe(code: int) -> str:
    return f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"


def run_once(unzipped: Path) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, str(VALGRIND_EXIT), "--child", str(unzipped)], capture_output=True,
                          text=True, timeout=600)
    return proc.returncode, proc.stderr[-300:]


def cli_once(name: str, tend: float, out: Path) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", "wheelrail.cli", "run", name, "--backend", "fmu", "--fmus", "python",
                           "--tend", str(tend), "--no-plot", "--out", str(out)], capture_output=True, text=True,
                          timeout=1800)
    code = proc.returncode
    if code == 0:
        try:
            json.loads((out / "summary.json").read_text())
        except (OSError, ValueError) as exc:
            return 1, f"exit 0 but no complete summary.json: {exc}"
    return code, proc.stderr[-300:]


def stress_cli(n: int, jobs: int, tend: float) -> dict:
    from wheelrail.io.scenario_files import builtin_names

    names = builtin_names()
    with tempfile.TemporaryDirectory(prefix="stress_cli_") as tmp:
        for name in names:  # build (and cache) each built-in's FMUs and fits once, untimed
            code, err = cli_once(name, tend, Path(tmp) / f"warm-{name}")
            if code != 0:
                raise SystemExit(f"{name}: the warm-up run failed ({describe(code)}): {err}")
        start = time.perf_counter()
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            results = list(pool.map(lambda i: (names[i % len(names)], *cli_once(names[i % len(names)], tend,
                                                                                  Path(tmp) / f"run-{i}")), range(n)))
        seconds = time.perf_counter() - start
    bad = Counter(f"{name}: {describe(code)}" for name, code, _ in results if code != 0)
    print(f"wheelrail run, {n} fresh processes over {len(names)} built-ins (--tend {tend} s, {jobs} at a time): "
          f"{sum(bad.values())} abnormal in {seconds:.0f} s  {dict(bad) or ''}", flush=True)
    for name, code, err in results:
        if code != 0:
            print(f"    e.g. {name}: ...{err.strip()[-160:]!r}", flush=True)
            break
    return {"cli_runs": n, "builtins": len(names), "tend": tend, "abnormal": sum(bad.values()), "exits": dict(bad),
            "seconds": seconds}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=200, help="processes per FMU and binary (default 200)")
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time (default 2)")
    parser.add_argument("--fmus", type=Path, help="folder to build into and keep (default: a temporary one)")
    parser.add_argument("--kinds", default=",".join(KINDS), help="FMUs (default Track,Vehicle,WheelRail)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--cli", type=int, default=0, help="instead: N wheelrail run processes over the built-ins")
    parser.add_argument("--tend", type=float, default=0.05, help="end time of each --cli run [s] (default 0.05)")
    args = parser.parse_args(argv)
    if args.cli:
        row = stress_cli(args.cli, args.jobs, args.tend)
        if args.json:
            args.json.write_text(json.dumps(row, indent=1))
        return 0

    with tempfile.TemporaryDirectory(prefix="stress_exit_") as tmp:
        unzipped = build(args.fmus or Path(tmp), args.kinds.split(","))
        print(f"{'FMU':10} {'binary':10} {'runs':>5} {'abnormal':>9} {'time [s]':>9}  exits", flush=True)
        rows = []
        for kind in args.kinds.split(","):
            for binary in BINARIES:
                start = time.perf_counter()
                with ThreadPoolExecutor(max_workers=args.jobs) as pool:
                    results = list(pool.map(lambda _: run_once(unzipped[binary][kind]), range(args.n)))
                seconds = time.perf_counter() - start
                bad = Counter(describe(code) for code, _ in results if code != 0)
                rows.append({"fmu": kind, "binary": binary, "runs": args.n, "abnormal": sum(bad.values()),
                             "exits": dict(bad), "seconds": seconds})
                sample = next((err for code, err in results if code != 0), "")
                print(f"{kind:10} {binary:10} {args.n:5d} {sum(bad.values()):9d} {seconds:9.1f}  "
                      f"{dict(bad) or ''}", flush=True)
                if sample:
                    print(f"    e.g. ...{sample.strip()[-160:]!r}", flush=True)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
