"""The FMI 3.0 standalone pair (per-contact arrays) against the FMI 2.0 standalone pair, side by
side in one run (issue 23).

    python bench/bench_fmi3.py [--calls 3000] [--json F]

For one wheel (paper-fig8c-dynamic: the chain on the dynamic track) and the bogie
(bogie-fig8c-dynamic: a vehicle file, two wheels), builds both kinds of the standalone
Track.fmu and Vehicle.fmu (the same C model core; building is not timed) and times, per FMU and
kind, one communication point as a master makes it: set the input(s), doStep, get every Float64
(Real) output.  FMI 2.0: fmpy's FMU2Slave setReal / doStep / getReal, one value reference per
contact; FMI 3.0: FMU3Slave setFloat64 / doStep / getFloat64, one value reference per array.
Through fmpy's list-taking Python methods (the column "fmpy", nothing subtracted), through
fmpy's ``fmi2*``/``fmi3*`` methods on arrays made once ("ctypes": the FMU's own cost plus
ctypes' and fmpy's per-call wrapper), as bare prototypes (``wheelrail.host.hot_calls.bare_call``,
pointers as addresses: "bare", what wheelrail's host makes without a C compiler), and as
wheelrail's host makes them ("host", ``wheelrail.host.hot_calls``: each call from a block of
its arguments made once, one pointer through ctypes, whatever the FMI version).
Mean over ``--calls`` points after a warm-up, best of 3 rounds, the two kinds
alternating round by round; the pair's cost is the sum of its FMUs'.  Microseconds per step.
The same points in C (bench/c/fmi_point_cost.c, compiled here with ``cc``: no Python, no
ctypes), the row "C": what the FMUs themselves cost; and "C al.", the same with each binary
rebuilt from its FMU's sources with every function and loop aligned (ALIGNED): a change
anywhere in the code moves where the hot loops land, which alone moves a point by up to ~8 %,
so this row compares the two FMI layers with that taken out.  Then the same pairs through wheelrail's
master (``run_scenario``, FMUSubsystem / FMU3Subsystem: what a ``wheelrail run --fmus standalone
--fmi 2|3`` pays), the simulation's ``wall_s`` per step over ``--tend`` s, best of 3 runs, the
versions alternating.
Wall times on this shared 2-core machine move by +-10 %.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import zipfile
from ctypes import addressof, byref, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

SCENARIOS = ("paper-fig8c-dynamic", "bogie-fig8c-dynamic")
#: Points before the timing (the first steps factor the Newmark matrix and fill caches).
WARM_UP = 50
ROUNDS = 3


def _open(path: Path, folder: Path):  # noqa: ANN202
    """(fmu, model description) initialised, for either FMI version."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(str(path))
    cls = FMU3Slave if md.fmiVersion.startswith("3") else FMU2Slave
    fmu = cls(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName=path.stem)
    fmu.instantiate()
    if cls is FMU2Slave:
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, md


def points(path: Path, folder: Path, u: float, h: float):  # noqa: ANN201
    """The two ways of making one point (fmpy, ctypes) of the FMU at ``path``, and its closer."""
    fmu, md = _open(path, folder)
    v3 = md.fmiVersion.startswith("3")
    n = int(next((v.start for v in md.modelVariables if v.name == "n_contacts"), 1))
    size = {v.name: (n if getattr(v, "dimensions", None) else 1) for v in md.modelVariables}
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
    vin, vout = [v.valueReference for v in inputs], [v.valueReference for v in outputs]
    n_in, n_out = sum(size[v.name] for v in inputs), sum(size[v.name] for v in outputs)
    values = [u] * n_in
    c_vin, c_in = (c_uint * len(vin))(*vin), (c_double * n_in)(*values)
    c_vout, c_out = (c_uint * len(vout))(*vout), (c_double * n_out)()
    flags, last = [c_bool() for _ in range(3)], c_double()
    out_args = (*(byref(f) for f in flags), byref(last))  # made once, as the arrays
    k = [0]

    if v3:
        def fmpy_point() -> None:
            fmu.setFloat64(vin, values)
            fmu.doStep(k[0] * h, h)
            fmu.getFloat64(vout, n_out)
            k[0] += 1

        def bare_point() -> None:
            fmu.fmi3SetFloat64(fmu.component, c_vin, len(vin), c_in, n_in)
            fmu.fmi3DoStep(fmu.component, k[0] * h, h, True, *out_args)
            fmu.fmi3GetFloat64(fmu.component, c_vout, len(vout), c_out, n_out)
            k[0] += 1
    else:
        def fmpy_point() -> None:
            fmu.setReal(vin, values)
            fmu.doStep(k[0] * h, h)
            fmu.getReal(vout)
            k[0] += 1

        def bare_point() -> None:
            fmu.fmi2SetReal(fmu.component, c_vin, len(vin), c_in)
            fmu.fmi2DoStep(fmu.component, k[0] * h, h, 1)
            fmu.fmi2GetReal(fmu.component, c_vout, len(vout), c_out)
            k[0] += 1

    from wheelrail.host.hot_calls import array_call, bare_call, step_call

    at_in, at_vals, at_out, at_outs = map(addressof, (c_vin, c_in, c_vout, c_out))
    flag_at = (*(addressof(f) for f in flags), addressof(last))
    if v3:
        array = (c_void_p, c_void_p, c_size_t, c_void_p, c_size_t)
        set3, get3 = bare_call(fmu, "fmi3SetFloat64", *array), bare_call(fmu, "fmi3GetFloat64", *array)
        step3 = bare_call(fmu, "fmi3DoStep", c_void_p, c_double, c_double, c_bool, *[c_void_p] * 4)

        def host_point() -> None:
            c = fmu.component
            if (set3(c, at_in, len(vin), at_vals, n_in) > 1 or step3(c, k[0] * h, h, True, *flag_at) > 1
                    or get3(c, at_out, len(vout), at_outs, n_out) > 1):
                raise RuntimeError("a bare FMI 3.0 call failed")
            k[0] += 1
    else:
        array = (c_void_p, c_void_p, c_size_t, c_void_p)
        set2, get2 = bare_call(fmu, "fmi2SetReal", *array), bare_call(fmu, "fmi2GetReal", *array)
        step2 = bare_call(fmu, "fmi2DoStep", c_void_p, c_double, c_double, c_int)

        def host_point() -> None:
            c = fmu.component
            if (set2(c, at_in, len(vin), at_vals) > 1 or step2(c, k[0] * h, h, 1) > 1
                    or get2(c, at_out, len(vout), at_outs) > 1):
                raise RuntimeError("a bare FMI 2.0 call failed")
            k[0] += 1

    set_in = array_call(fmu, "fmi3SetFloat64" if v3 else "fmi2SetReal", c_vin, c_in, n_in)
    get_out = array_call(fmu, "fmi3GetFloat64" if v3 else "fmi2GetReal", c_vout, c_out, n_out)
    block, step = step_call(fmu, v3)

    def hot_point() -> None:
        block.t, block.h = k[0] * h, h
        if set_in() > 1 or step() > 1 or get_out() > 1:
            raise RuntimeError("an FMI call failed")
        k[0] += 1

    def close() -> None:
        fmu.terminate()
        fmu.freeInstance()

    return (fmpy_point, bare_point, host_point, hot_point), close


def _mean_us(point, calls: int) -> float:  # noqa: ANN001
    start = time.perf_counter()
    for _ in range(calls):
        point()
    return (time.perf_counter() - start) / calls * 1e6


def compare(fmus: dict[str, Path], folder: Path, u: float, h: float, calls: int) -> dict[str, list[float]]:
    """{"2": [fmpy, ctypes, bare, host], "3": [...]} best-of-ROUNDS microseconds, the kinds alternating."""
    opened = {v: points(path, folder / v, u, h) for v, path in fmus.items()}
    n_ways = len(next(iter(opened.values()))[0])
    best = {v: [float("inf")] * n_ways for v in fmus}
    for way in range(n_ways):
        for v, (ways, _) in opened.items():
            for _ in range(WARM_UP):
                ways[way]()
        for _ in range(ROUNDS):
            for v, (ways, _) in opened.items():
                best[v][way] = min(best[v][way], _mean_us(ways[way], calls))
    for _, close in opened.values():
        close()
    return best


C_TOOL = Path(__file__).parent / "c" / "fmi_point_cost.c"


def _refs(md) -> tuple[str, int, str, int]:  # noqa: ANN001
    """The value references of the inputs and of the Float64 (Real) outputs, comma-separated,
    with their numbers of values (arrays count their elements)."""
    n = int(next((v.start for v in md.modelVariables if v.name == "n_contacts"), 1))
    rows = {"input": [], "output": []}
    for v in md.modelVariables:
        if v.causality in rows and v.type in ("Real", "Float64"):
            rows[v.causality].append((v.valueReference, n if getattr(v, "dimensions", None) else 1))
    ins, outs = rows["input"], rows["output"]
    return (",".join(str(r) for r, _ in ins), sum(c for _, c in ins),
            ",".join(str(r) for r, _ in outs), sum(c for _, c in outs))


#: Code alignment for the row "C aligned": each function and loop on its own cache line, so that
#: where the linker puts the hot loops (which moves with any other code) does not time them.
ALIGNED = ("-falign-functions=64", "-falign-loops=32")


def c_points(fmus: dict[str, Path], folder: Path, h: float, calls: int, aligned: bool = False) -> dict[str, float]:
    """{"2": us, "3": us} per point of each version's FMU, measured in C; ``aligned``: each binary
    rebuilt from the FMU's own sources with ALIGNED added to the build's flags."""
    from fmu_src.standalone_compile import compile_sources

    import subprocess

    from fmpy import read_model_description

    folder.mkdir(parents=True, exist_ok=True)
    tool = folder / "fmi_point_cost"
    subprocess.run(["cc", "-std=c99", "-O2", "-o", str(tool), str(C_TOOL), "-ldl"], check=True)
    args = [str(tool), str(10 * calls), repr(h)]
    for v, path in fmus.items():
        unzipped = folder / f"c{v}"
        with zipfile.ZipFile(path) as z:
            z.extractall(unzipped)
        md = read_model_description(str(unzipped))
        ident = md.coSimulation.modelIdentifier
        platform = "linux64" if v == "2" else "x86_64-linux"
        ins, n_in, outs, n_out = _refs(md)
        lib = str(unzipped / "binaries" / platform / f"{ident}.so")
        if aligned:
            lib = str(compile_sources(unzipped / "sources", unzipped / f"{ident}-aligned.so", ALIGNED))
        if v == "2":
            args += ["2", lib, md.guid, (unzipped / "resources").as_uri(), ins, outs, "-"]
        else:
            args += ["3", lib, md.instantiationToken, str(unzipped / "resources") + "/", ins, str(n_in), outs,
                     str(n_out)]
    two, three = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
    return {"2": float(two), "3": float(three)}


def master_per_step(scenario, dirs: dict[str, Path], tend: float) -> dict[str, float]:  # noqa: ANN001
    """{"2": us, "3": us}: wheelrail's master's wall_s per step with each pair, best of ROUNDS."""
    from wheelrail import run_scenario

    s = scenario.replace(fmus="standalone", tend=tend, x_obs=[])
    best = {v: float("inf") for v in dirs}
    for _ in range(ROUNDS):
        for v, folder in dirs.items():
            result = run_scenario(s.replace(fmi=v), backend="fmu", fmu_dir=folder).result
            best[v] = min(best[v], 1e6 * result.wall_s / (result.t.size - 1))
    return best


def main(argv: list[str] | None = None) -> int:
    from fmu_src.standalone_build import build_standalone_fmus
    from wheelrail.io.scenario_files import builtin

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="communication points timed per round (default 3000)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--tend", type=float, default=0.3, help="[s] the master's runs (default 0.3)")
    args = parser.parse_args(argv)
    results: dict = {}
    print(f"FMI per step (set inputs + doStep + get outputs), best of {ROUNDS} x {args.calls} [us]:")
    print(f"{'scenario':22} {'FMU':8} {'calls':6} {'FMI 2.0':>8} {'FMI 3.0':>8} {'3.0/2.0':>8}")
    with tempfile.TemporaryDirectory(prefix="bench_fmi3_") as tmp:
        for name in SCENARIOS:
            s = builtin(name)
            built = {v: build_standalone_fmus(s, Path(tmp, name, f"fmi{v}"), v) for v in ("2", "3")}
            inputs = {"Track": s.P0 / s.n_contacts, "Vehicle": 1e-4}  # a wheel load [N]; a rail displacement [m]
            costs = results.setdefault(name, {})
            for i, fmu in enumerate(("Track", "Vehicle")):
                costs[fmu] = compare({v: built[v][i] for v in built}, Path(tmp, name, fmu), inputs[fmu], s.run.step,
                                     args.calls)
            for i, fmu in enumerate(("Track", "Vehicle")):
                for aligned in (False, True):
                    c_cost = c_points({v: built[v][i] for v in built}, Path(tmp, name, f"{fmu}-c{int(aligned)}"),
                                      s.run.step, args.calls, aligned)
                    for v in ("2", "3"):
                        costs[fmu][v].append(c_cost[v])
            costs["pair"] = {v: [a + b for a, b in zip(costs["Track"][v], costs["Vehicle"][v])] for v in ("2", "3")}
            for fmu in ("Track", "Vehicle", "pair"):
                for j, calls in enumerate(("fmpy", "ctypes", "bare", "host", "C", "C al.")):
                    two, three = costs[fmu]["2"][j], costs[fmu]["3"][j]
                    print(f"{name:22} {fmu:8} {calls:6} {two:8.2f} {three:8.2f} {three / two:8.2f}", flush=True)
            costs["master"] = master_per_step(s, {v: built[v][0].parent for v in built}, args.tend)
            two, three = costs["master"]["2"], costs["master"]["3"]
            print(f"{name:22} {'run':8} {'master':6} {two:8.2f} {three:8.2f} {three / two:8.2f}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
