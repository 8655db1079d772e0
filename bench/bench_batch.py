"""Batched engine benchmark (issue 14): 10,000 cases of paper-fig8c-dynamic in lockstep.

    python bench/bench_batch.py [--subset 20] [--batch-size 10000] [--scaling 1,10,100,1000] [--dask 4000]

The study: v x wavelength x depth = 25 x 20 x 20 over ranges that include contact loss
(docs/batch/contact-loss-study.toml, the grid of ``wheelrail sweep``).  Prints, in one run:

* the serial direct loop (``run_case``, backend "direct", one process) on ``--subset`` cases
  spread over the grid, each case's fit made beforehand, so the mean per case is the
  direct loop's steady cost;
* the whole study through the batch engine in one process on one core (``run_batch_records``
  on batches of ``--batch-size``, the sweep worker's function, set-up included), in a fresh
  process whose peak RSS is reported, and its ratio to the serial loop's estimate for the
  10,000 cases (the subset's mean x 10,000 plus the 25 fits);
* the batch's results against the direct ones on the subset (max relative difference of the
  metrics; 0 means identical bits);
* the cost per case-step against B (each B the first B cases of a fixed shuffle, full 0.6 s);
* ``--dask`` cases (whole speeds of the grid, spread over its range) through ``run_sweep
  --backend batch`` on a running local cluster of one and of two workers, both in the
  batches two workers get by default, and the ratio.

Every timed run also reports the cores other processes used meanwhile (this machine is
shared): a ratio measured while something else takes a core means little.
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

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core; threaded BLAS only slows the fits here

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import OtherLoad  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "docs" / "batch" / "contact-loss-study.toml"
METRICS = ("w0_bar_max", "P_max", "P_min", "contact_loss_s", "iterations_mean", "iterations_max", "steps",
           "flagged_steps")


def study_cases(backend: str = "batch") -> list:
    from wheelrail.sweep.spec import expand, load_sweep

    return expand(load_sweep(STUDY).with_overrides(backend=backend))


def spread(cases: list, n: int) -> list:
    """n cases evenly spread over the grid's order (every speed, wavelength and depth range)."""
    step = len(cases) / n
    return [cases[int(i * step + step / 2)] for i in range(n)]


def warm_fits(cases: list) -> None:
    from wheelrail.model.assemble import track_setup
    from wheelrail.io.scenario_files import from_dict

    for v in sorted({c.scenario["v"] for c in cases}):
        track_setup(from_dict({**cases[0].scenario, "v": v}))


def serial_direct(cases: list) -> tuple[float, float, list[dict]]:
    """(wall [s], CPU time [s], records) of the direct loop over the cases."""
    from wheelrail.sweep.cases import run_case

    start, cpu = time.perf_counter(), time.process_time()
    records = [run_case({**c.scenario, "backend": "direct"}) for c in cases]
    return time.perf_counter() - start, time.process_time() - cpu, records


CHILD = """
import json, sys, time
sys.path.insert(0, {bench!r})
import bench_batch as b
from pathlib import Path
from wheelrail.sweep.batch import run_batch_records
def hwm():
    return next(int(l.split()[1]) for l in Path("/proc/self/status").read_text().splitlines() if l.startswith("VmHWM:"))
cases = b.study_cases()
n, size = int(sys.argv[1]), int(sys.argv[2])
cases = cases[:n] if n < len(cases) else cases
base = hwm()
start, cpu = time.perf_counter(), time.process_time()
records = []
for i in range(0, len(cases), size):
    records += run_batch_records([dict(c.scenario) for c in cases[i:i + size]])
wall, cpu = time.perf_counter() - start, time.process_time() - cpu
ok = sum(r["status"] != "error" for r in records)
loss = sum(r["status"] != "error" and r["contact_loss_s"] > 0 for r in records)
print(json.dumps({{"wall": wall, "cpu": cpu, "base_kib": base, "peak_kib": hwm(), "ok": ok,
                  "n": len(records), "loss": loss}}))
"""


def batch_child(n: int, size: int) -> dict:
    """Run the first n study cases in batches of ``size`` in a fresh process."""
    code = CHILD.format(bench=str(Path(__file__).resolve().parent))
    out = subprocess.run([sys.executable, "-c", code, str(n), str(size)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def scaling(cases: list, sizes: list[int]) -> list[tuple[int, float, float, float]]:
    """(B, wall [s], wall and CPU cost per case-step [us]) for the first B of the cases, in one batch."""
    import random

    from wheelrail.run import run_batch
    from wheelrail.io.scenario_files import from_dict

    order = cases[:]
    random.Random(14).shuffle(order)
    out = []
    for B in sizes:
        scenarios = [from_dict(c.scenario) for c in order[:B]]
        start, cpu = time.perf_counter(), time.process_time()
        outcomes = run_batch(scenarios)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        steps = outcomes[0].metrics["steps"]
        out.append((B, wall, wall / (B * steps) * 1e6, cpu / (B * steps) * 1e6))
    return out


def compare(direct: list[dict], batch: dict, cases: list) -> tuple[float, int]:
    """(max relative difference over the metrics, cases compared)."""
    worst, n = 0.0, 0
    for c, ref in zip(cases, direct):
        got = batch.get(c.case_id)
        if got is None or ref["status"] == "error":
            continue
        n += 1
        for k in METRICS:
            a, b = float(got[k]), float(ref[k])
            worst = max(worst, abs(a - b) / abs(b) if b else abs(a))
    return worst, n


def dask_runs(n: int, repeat: int = 1) -> tuple[int, int, dict[int, list[tuple[float, float]]]]:
    """(cases, batch size, {workers: [(wall of run_sweep on a running cluster, other load)]})
    for the study restricted to n // 400 speeds spread over its range (400 cases each), one
    and two workers alternately, ``repeat`` times."""
    from distributed import Client

    from wheelrail.model.batch import default_batch_size
    from wheelrail.sweep.executor import local_cluster
    from wheelrail.sweep.run import SweepOptions, run_sweep
    from wheelrail.sweep.spec import Axis, SweepSpec, expand, load_sweep
    from wheelrail.sweep.store import StoreFormat

    spec = load_sweep(STUDY)
    v = spec.axes[0]
    k = max(1, min(len(v.values), n // 400))
    speeds = tuple(v.values[int(i * len(v.values) / k)] for i in range(k))
    sub = SweepSpec(spec.name, spec.base, (Axis(v.name, speeds), *spec.axes[1:]), spec.mode)
    cases = expand(sub.with_overrides(backend="batch"))
    size = default_batch_size(len(cases), 2)  # the same batches for both: what two workers get by default
    out: dict[int, list[tuple[float, float]]] = {1: [], 2: []}
    for workers in (1, 2) * repeat:
        with local_cluster(workers) as cluster:
            addr = cluster.scheduler_address
            with Client(addr) as client:  # the workers' imports and fits, before timing
                client.run(warm_fits, cases)
            with tempfile.TemporaryDirectory() as tmp:
                options = SweepOptions(Path(tmp), StoreFormat.CSV, backend="batch", scheduler=addr,
                                       batch_size=size, progress=False)
                other = OtherLoad()
                with other:
                    start = time.perf_counter()
                    report = run_sweep(sub, options)
                    wall = time.perf_counter() - start
                assert report.ok + report.warnings == len(cases), report
            out[workers].append((wall, other.samples[0]))
    return len(cases), size, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=0, help="only the first N cases of the study (0: all)")
    ap.add_argument("--subset", type=int, default=20, help="cases of the serial direct loop")
    ap.add_argument("--batch-size", type=int, default=10_000, help="cases per batch of the one-core run")
    ap.add_argument("--scaling", default="1,10,100,1000", help="batch sizes B of the cost per case-step")
    ap.add_argument("--dask", type=int, default=4000, help="cases of the one- against two-worker runs (0: skip)")
    ap.add_argument("--repeat", type=int, default=1, help="one- and two-worker runs, alternately, N times each")
    ap.add_argument("--only-dask", action="store_true", help="only the one- against two-worker runs")
    args = ap.parse_args()
    print(f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} at start, "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    if args.only_dask:
        return _print_dask(args)
    cases = study_cases()
    cases = cases[:args.cases] if args.cases else cases
    subset = spread(cases, args.subset)
    speeds = len({c.scenario["v"] for c in cases})
    warm_fits(subset)
    serial_direct(subset[:1])  # imports

    other = OtherLoad()
    with other:
        t_serial, c_serial, direct_records = serial_direct(subset)
    per_case, cpu_case = t_serial / len(subset), c_serial / len(subset)
    t_fit = _fit_time()
    estimate, cpu_estimate = per_case * len(cases) + speeds * t_fit, cpu_case * len(cases) + speeds * t_fit
    print(f"\nserial direct loop: {len(subset)} cases in {t_serial:.2f} s = {per_case:.3f} s/case, CPU "
          f"{cpu_case:.3f} s/case (other load {other.samples[-1]:.2f} core); one fit {t_fit:.3f} s")
    print(f"  estimate for the {len(cases)} cases: {estimate:.0f} s = {estimate / 3600:.2f} h on one core "
          f"(CPU {cpu_estimate:.0f} s)")

    with other:
        child = batch_child(len(cases), args.batch_size)
    wall, cpu = child["wall"], child["cpu"]
    print(f"\nbatch engine, one process, one core: {child['n']} cases in batches of {args.batch_size}: "
          f"{wall:.1f} s = {wall / 60:.2f} min, CPU {cpu:.1f} s (other load {other.samples[-1]:.2f} core)")
    print(f"  {child['ok']} ran to the end, {child['loss']} lose contact; peak RSS {child['peak_kib'] / 1024:.0f} MiB "
          f"({child['base_kib'] / 1024:.0f} MiB after the imports)")
    print(f"  ratio to the serial direct loop: {estimate / wall:.1f}x in wall time, {cpu_estimate / cpu:.1f}x in CPU "
          "time  (targets: >= 30x, moonshot 100x)")

    checked = _batch_records_for(subset)
    worst, n = compare(direct_records, checked, subset)
    print(f"\nequality on the subset: {n} cases, max relative difference of the metrics {worst:.3g}")

    sizes = [int(x) for x in args.scaling.split(",") if x]
    print("\ncost per case-step against B (full 0.6 s cases, one process):")
    print(f"  {'B':>6s} {'wall [s]':>9s} {'us per case-step':>17s} {'CPU us':>8s}")
    with other:
        for B, w, us, cus in scaling(cases, sizes):
            print(f"  {B:6d} {w:9.2f} {us:17.3f} {cus:8.3f}")
    steps = round(cases[0].scenario["tend"] / cases[0].scenario["step"])
    print(f"  {len(cases):6d} {wall:9.2f} {wall / (len(cases) * steps) * 1e6:17.3f} "
          f"{cpu / (len(cases) * steps) * 1e6:8.3f}   (the one-core run above)")
    print(f"  direct loop: {per_case / steps * 1e6:.1f} us per case-step, CPU {cpu_case / steps * 1e6:.1f} "
          f"(other load during the scaling runs {other.samples[-1]:.2f} core)")

    if args.dask:
        _print_dask(args)


def _print_dask(args: argparse.Namespace) -> None:
    n, size, runs = dask_runs(args.dask, args.repeat)
    print(f"\nrun_sweep --backend batch, {n} cases on a running local cluster, batches of {size}:")
    for (w1, o1), (w2, o2) in zip(runs[1], runs[2]):
        print(f"  one worker {w1:.1f} s (other load {o1:.2f}), two workers {w2:.1f} s (other load {o2:.2f}): "
              f"{w1 / w2:.2f}x  (target >= 1.8x)")
    best1, best2 = min(w for w, _ in runs[1]), min(w for w, _ in runs[2])
    print(f"  best of {len(runs[1])}: {best1:.1f} s / {best2:.1f} s = {best1 / best2:.2f}x")


def _fit_time() -> float:
    from track_model.params import TrackParams
    from track_model.realisation import fit_receptance

    start = time.perf_counter()
    fit_receptance(TrackParams(), 123.456)
    return time.perf_counter() - start


def _batch_records_for(cases: list) -> dict:
    from wheelrail.sweep.batch import run_batch_records

    return dict(zip((c.case_id for c in cases), run_batch_records([dict(c.scenario) for c in cases])))


if __name__ == "__main__":
    main()
