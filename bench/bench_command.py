"""What a user waits for: ``wheelrail run NAME`` as a whole command, first run and again.

    python bench/bench_command.py [--names NAME ...] [--backend fmu|direct] [--fmus auto|standalone|python]

Each built-in runs as a fresh ``wheelrail run`` process, first with an empty cache
(``WHEELRAIL_CACHE`` a new folder: fits and FMU builds included), then again with that cache
warm.  The table gives the command's wall time as the shell sees it, and the parts that
summary.json's ``timings`` reports (set-up = resolve + fits / FMU build or cache, simulation =
``wall_s``, gauges, writing); the last columns are the whole command over the warm simulation,
the ratios issue 21 asks about.  Run on a quiet machine: the parts share its cores.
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

NAMES = ("paper-fig8c-dynamic", "bogie-fig8c-dynamic", "car-fig8c-dynamic")


def run_once(name: str, backend: str, cache: Path, out: Path, fmus: str = "auto") -> dict[str, float]:
    env = {**os.environ, "WHEELRAIL_CACHE": str(cache)}
    start = time.perf_counter()
    kind = ["--fmus", fmus] if backend == "fmu" else []
    proc = subprocess.run([sys.executable, "-m", "wheelrail.cli", "run", name, "--backend", backend, *kind,
                           "--out", str(out)], env=env, capture_output=True, text=True)
    command = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{name}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    t = json.loads((out / "summary.json").read_text())["timings"]
    return {"command": command, "setup": t["resolve_s"] + t["setup_s"], "simulate": t["simulate_s"],
            "gauges": t["postprocess_s"], "write": t["write_s"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", nargs="*", default=list(NAMES))
    ap.add_argument("--backend", default="fmu", choices=("fmu", "direct"))
    ap.add_argument("--fmus", default="auto", choices=("auto", "standalone", "python"),
                    help="the fmu backend's kind of FMU (default auto, the command's default)")
    args = ap.parse_args(argv)
    print(f"backend {args.backend} (fmus {args.fmus}); seconds; ratios are the whole command over the warm simulation")
    print(f"{'scenario':24s} {'run':5s} {'command':>8s} {'set-up':>7s} {'simul.':>7s} {'gauges':>7s} "
          f"{'write':>6s} {'ratio':>6s}")
    for name in args.names:
        with tempfile.TemporaryDirectory(prefix="wheelrail-bench-") as tmp:
            cache = Path(tmp, "cache")
            rows = [("first", run_once(name, args.backend, cache, Path(tmp, "first"), args.fmus)),
                    ("again", run_once(name, args.backend, cache, Path(tmp, "again"), args.fmus))]
        warm = rows[1][1]["simulate"]
        for label, r in rows:
            print(f"{name:24s} {label:5s} {r['command']:8.2f} {r['setup']:7.2f} {r['simulate']:7.2f} "
                  f"{r['gauges']:7.2f} {r['write']:6.2f} {r['command'] / warm:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
