"""Sweep benchmark: the distributed path against a serial loop in one process.

    python bench/bench_sweep.py [--cases 16] [--tend 0.3] [--workers 2] [--short 64] [--backend direct]

Prints, side by side:

* the speed-up on ``--cases`` cases of ``--tend`` s (paper-fig8c over a v x wavelength grid)
  with ``--workers`` local worker processes against ``run_case`` in a loop in this process,
  both end to end (``run_sweep`` starting its own LocalCluster) and on a cluster already up;
* the per-case overhead of the distributed path, from ``--short`` trivially short cases
  (10 steps): extra worker-seconds per case over the serial loop, and the client's cost of
  appending one row (parquet part file / csv line, each fsync'd);
* the memory (peak RSS) and time of one full case in a fresh process, per backend (the FMU
  one when fmu_src.build is there; its first run builds the FMUs into the cache), and of
  the Dask worker processes, for sizing a large study (docs/sweeps.md).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from wheelrail.sweep.run import SweepOptions, local_cluster, run_case, run_sweep
from wheelrail.sweep.spec import expand, parse_sweep
from wheelrail.sweep.store import StoreFormat, open_store, read_results


def grid_spec(n: int, tend: float, backend: str):
    """n cases: v in a range x two wavelengths (the corrugation from x = 1 m is reached)."""
    speeds = [40.0 + 80.0 * i / max(1, n // 2 - 1) for i in range(max(1, n // 2))]
    return parse_sweep({
        "scenario": "paper-fig8c", "tend": tend, "x_z1": 1.0, "backend": backend,
        "grid": {"v": speeds, "wavelength": [1.0, 0.5]},
    }, name=f"bench{n}")


CLK_TCK = os.sysconf("SC_CLK_TCK")


def _busy_jiffies() -> int:
    """Non-idle CPU time of the whole machine [jiffies] (/proc/stat)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    return sum(fields) - fields[3] - fields[4]  # minus idle and iowait


def _tree_jiffies(root: int) -> int:
    """utime + stime of ``root`` and all its descendants alive now [jiffies]."""
    parent, ticks = {}, {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            rest = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        pid = int(stat.parent.name)
        parent[pid] = int(rest[1])
        ticks[pid] = sum(int(x) for x in rest[11:15])  # utime, stime, and of waited-for children
    tree, frontier = {root}, [root]
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier and p not in tree]
        tree.update(kids)
        frontier = kids
    return sum(ticks.get(p, 0) for p in tree)


class OtherLoad:
    """Cores used by processes outside this benchmark's tree while it timed something: a
    shared machine makes a speed-up meaningless unless this is near 0."""

    def __init__(self) -> None:
        self.samples: list[float] = []

    def __enter__(self) -> "OtherLoad":
        self._t, self._busy, self._own = time.perf_counter(), _busy_jiffies(), _tree_jiffies(os.getpid())
        return self

    def __exit__(self, *exc) -> None:  # noqa: ANN002
        dt = time.perf_counter() - self._t
        other = (_busy_jiffies() - self._busy) - (_tree_jiffies(os.getpid()) - self._own)
        self.samples.append(max(0.0, other / CLK_TCK / dt))


def serial(spec) -> float:
    start = time.perf_counter()
    for case in expand(spec):
        record = run_case(case.scenario)
        assert record["status"] == "ok", record
    return time.perf_counter() - start


def distributed(spec, workers: int, scheduler: str | None,
                fmt: StoreFormat = StoreFormat.PARQUET) -> tuple[float, float]:
    """(wall time of run_sweep, mean time of one case on its worker) [s]."""
    with tempfile.TemporaryDirectory() as tmp:
        options = SweepOptions(Path(tmp), fmt, workers=None if scheduler else workers, scheduler=scheduler,
                               progress=False)
        start = time.perf_counter()
        report = run_sweep(spec, options)
        wall = time.perf_counter() - start
        rows = read_results(tmp)[0]
    assert report.ok == report.total, report
    return wall, sum(r["case_s"] for r in rows) / len(rows)


def append_cost(fmt: StoreFormat, n: int = 200) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        case = expand(grid_spec(2, 0.01, "direct"))[0]
        store = open_store(Path(tmp), fmt, (), {"param_keys": []})
        row = {"case_id": case.case_id, "status": "ok", "error": "", "P_max": 1.0, "scenario": dict(case.scenario)}
        start = time.perf_counter()
        for i in range(n):
            store.append({**row, "case_id": f"{i:016x}"})
        per_row = (time.perf_counter() - start) / n
        size = sum(p.stat().st_size for p in Path(tmp).rglob("*") if p.is_file() and p.name != "sweep.json")
    return per_row, size / n


MEMORY_PROBE = """
import sys, time
from pathlib import Path
from wheelrail.sweep.run import run_case
from wheelrail.sweep.spec import expand, parse_sweep
def hwm():
    return next(int(l.split()[1]) for l in Path("/proc/self/status").read_text().splitlines() if l.startswith("VmHWM:"))
base = hwm()
spec = parse_sweep({"scenario": "paper-fig8c", "backend": sys.argv[1]})
t = time.perf_counter(); rec = run_case(expand(spec)[0].scenario); t = time.perf_counter() - t
print(base, hwm(), t, rec["status"])
"""


def _peak_rss_mib() -> float:
    """VmHWM of this process [MiB] (getrusage's ru_maxrss would include the parent's, since
    Linux carries it across fork and exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def memory_probe(backend: str) -> tuple[float, float, float, str]:
    """(RSS after imports, peak RSS, seconds, status) of one full paper-fig8c case (0.6 s)."""
    out = subprocess.run([sys.executable, "-c", MEMORY_PROBE, backend], capture_output=True, text=True, check=True)
    base, peak, secs, status = out.stdout.split()
    return int(base) / 1024, int(peak) / 1024, float(secs), status


def _have_fmu_builder() -> bool:
    try:
        import fmu_src.build  # noqa: F401
    except ImportError:
        return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--tend", type=float, default=0.3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--short", type=int, default=64, help="trivially short cases for the overhead")
    ap.add_argument("--backend", choices=("direct", "fmu"), default="direct")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for the timed runs (a shared machine is noisy)")
    args = ap.parse_args()
    from distributed import Client

    print(f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} at start")
    spec = grid_spec(args.cases, args.tend, args.backend)
    short = grid_spec(args.short, 0.0008, args.backend)  # 10 steps of 8e-5 s
    serial(grid_spec(2, 0.01, args.backend))  # warm-up: imports, caches
    best = min
    start = time.perf_counter()
    with local_cluster(args.workers) as cluster:  # the cluster run_sweep starts, kept running
        t_startup = time.perf_counter() - start
        addr = cluster.scheduler_address
        distributed(grid_spec(2, 0.01, args.backend), args.workers, addr)  # warm the workers' imports
        serial_runs, warm_runs, e2e_runs, other = [], [], [], OtherLoad()
        for _ in range(args.repeat):  # interleaved, so that a burst of load hits all three
            with other:
                serial_runs.append(serial(spec))
            with other:
                warm_runs.append(distributed(spec, args.workers, addr))
            with other:  # run_sweep starting (and stopping) its own LocalCluster
                e2e_runs.append(distributed(spec, args.workers, None)[0])
        t_serial, t_end_to_end = best(serial_runs), best(e2e_runs)
        t_warm, t_case_worker = best(warm_runs)
        t_short_serial = best(serial(short) for _ in range(args.repeat))
        t_short_dist = best(distributed(short, args.workers, addr)[0] for _ in range(args.repeat))
        t_short_csv = best(distributed(short, args.workers, addr, StoreFormat.CSV)[0] for _ in range(args.repeat))
        with Client(addr) as client:
            worker_rss = sorted(client.run(_peak_rss_mib).values())
    pq_row, pq_size = append_cost(StoreFormat.PARQUET)
    csv_row, csv_size = append_cost(StoreFormat.CSV)
    probes = {be: memory_probe(be) for be in ("direct", "fmu") if be == "direct" or _have_fmu_builder()}

    n, w = args.cases, args.workers
    print(f"\n{n} cases of tend {args.tend} s ({args.backend} backend), {w} workers, best of {args.repeat}")
    print(f"  {'serial loop, one process':44s} {t_serial:7.2f} s   {t_serial / n:6.3f} s/case")
    print(f"  {'run_sweep end to end (own LocalCluster)':44s} {t_end_to_end:7.2f} s   "
          f"speed-up {t_serial / t_end_to_end:4.2f}x")
    print(f"  {'run_sweep on a running cluster':44s} {t_warm:7.2f} s   speed-up {t_serial / t_warm:4.2f}x")
    print(f"  {'  one case on its worker (mean)':44s} {t_case_worker:7.3f} s   vs {t_serial / n:.3f} s serial")
    print(f"  {'LocalCluster start-up':44s} {t_startup:7.2f} s")
    print("  each repeat: serial / on a running cluster / end to end [s], speed-ups, other processes' cores")
    for i, (ts, (tw, _), te) in enumerate(zip(serial_runs, warm_runs, e2e_runs)):
        o = other.samples[3 * i:3 * i + 3]
        print(f"    {i + 1}: {ts:6.2f} / {tw:6.2f} / {te:6.2f}   {ts / tw:4.2f}x / {ts / te:4.2f}x   "
              f"other {o[0]:.2f} / {o[1]:.2f} / {o[2]:.2f}")
    m = args.short
    overhead = (t_short_dist * w - t_short_serial) / m
    overhead_csv = (t_short_csv * w - t_short_serial) / m
    print(f"\n{m} trivially short cases (10 steps), running cluster")
    print(f"  {'serial loop':44s} {t_short_serial:7.2f} s   {t_short_serial / m * 1e3:6.1f} ms/case")
    print(f"  {'distributed, parquet':44s} {t_short_dist:7.2f} s   overhead {overhead * 1e3:6.1f} worker-ms/case")
    print(f"  {'distributed, csv':44s} {t_short_csv:7.2f} s   overhead {overhead_csv * 1e3:6.1f} worker-ms/case")
    print(f"  {'client: append one row, parquet part':44s} {pq_row * 1e3:7.2f} ms   {pq_size / 1024:5.1f} KiB/row")
    print(f"  {'client: append one row, csv line':44s} {csv_row * 1e3:7.2f} ms   {csv_size / 1024:5.1f} KiB/row")
    print("\none full paper-fig8c case (tend 0.6 s, 7500 steps) in a fresh process")
    for be, (base, peak, full_s, status) in probes.items():
        print(f"  {be:6s} backend: {full_s:5.2f} s ({status}), RSS after imports {base:.0f} MiB, peak {peak:.0f} MiB")
    print(f"  Dask worker processes after the runs above: peak RSS {', '.join(f'{r:.0f}' for r in worker_rss)} MiB")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
