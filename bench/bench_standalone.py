"""The standalone (C) FMUs against the Python FMUs, side by side in one run (issue 20).

    python bench/bench_standalone.py [--scenario paper-fig7c] [--calls 3000] [--repeat 2] [--json F]

Builds both kinds of Track.fmu and Vehicle.fmu for the scenario (the Python pair from the FMU
cache, the standalone pair into a temporary folder; building is not timed), then:

* **FMI per step**: per FMU and kind, one instance through fmpy with the scenario's parameters,
  the time of one communication point as a master makes it -- fmi2SetReal of the input(s),
  fmi2DoStep, fmi2GetReal of the Real outputs -- over ``--calls`` points, best of 3, in
  microseconds, four ways: fmpy's list-taking methods ("fmpy"), its ``fmi2*`` methods on
  arrays made once ("ctypes"), bare ctypes prototypes ("bare", ``wheelrail.host.hot_calls.bare_call``:
  what wheelrail's host makes without a C compiler), and the calls wheelrail's host makes
  ("host", ``wheelrail.host.hot_calls``: each call from a block of its arguments, one pointer
  through ctypes); the pair's cost is the sum of its two FMUs';
* the same points timed in C (bench/c/fmi_point_cost.c, compiled here with ``cc``: no Python
  host, no ctypes; the Python FMU runs its embedded interpreter), both kinds alternating, the
  row "C": what the FMUs themselves cost per point;
* **the run**: the scenario through wheelrail's master with each pair (and the direct backend),
  the stepping's wall time (``wall_s``), best of ``--repeat``.

Wall times on this shared 2-core machine move by +-10 %.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import zipfile
from pathlib import Path

#: Points before the timing (the first steps factor the Newmark matrix and fill caches).
WARM_UP = 50


def _fmu(path: Path, folder: Path, params: dict):  # noqa: ANN202
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=path.stem)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in params.items():
        var = by_name[name]
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                  "String": fmu.setString}[var.type]
        setter([var.valueReference], [value])
    fmu.exitInitializationMode()
    return fmu, md


def call_us(path: Path, folder: Path, params: dict, u: float, h: float, calls: int) -> tuple[float, ...]:
    """Best of 3 mean times [us] of set input(s) + doStep + get outputs: through fmpy's
    FMU2Slave list-taking methods, its fmi2* methods on arrays made once (the FMU's own cost plus
    ctypes' and fmpy's wrapper), bare prototypes, and the calls of wheelrail's host."""
    from ctypes import addressof, c_double, c_int, c_size_t, c_uint, c_void_p

    from wheelrail.host.hot_calls import array_call, bare_call, step_call

    fmu, md = _fmu(path, folder, params)
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    values = [u] * len(inputs)
    vr_in, val_in = (c_uint * len(inputs))(*inputs), (c_double * len(inputs))(*values)
    vr_out, val_out = (c_uint * len(outputs))(*outputs), (c_double * len(outputs))()
    k = 0

    def fmpy_point() -> None:
        fmu.setReal(inputs, values)
        fmu.doStep(k * h, h)
        fmu.getReal(outputs)

    def bare_point() -> None:
        fmu.fmi2SetReal(fmu.component, vr_in, len(inputs), val_in)
        fmu.fmi2DoStep(fmu.component, k * h, h, 1)
        fmu.fmi2GetReal(fmu.component, vr_out, len(outputs), val_out)

    array = (c_void_p, c_void_p, c_size_t, c_void_p)
    set2, get2 = bare_call(fmu, "fmi2SetReal", *array), bare_call(fmu, "fmi2GetReal", *array)
    step2 = bare_call(fmu, "fmi2DoStep", c_void_p, c_double, c_double, c_int)
    at = tuple(map(addressof, (vr_in, val_in, vr_out, val_out)))

    def host_point() -> None:
        c = fmu.component
        if (set2(c, at[0], len(inputs), at[1]) > 1 or step2(c, k * h, h, 1) > 1
                or get2(c, at[2], len(outputs), at[3]) > 1):
            raise RuntimeError("a bare FMI call failed")

    set_in = array_call(fmu, "fmi2SetReal", vr_in, val_in, len(inputs))
    get_out = array_call(fmu, "fmi2GetReal", vr_out, val_out, len(outputs))
    block, step = step_call(fmu, fmi3=False)

    def hot_point() -> None:
        block.t, block.h = k * h, h
        if set_in() > 1 or step() > 1 or get_out() > 1:
            raise RuntimeError("an FMI call failed")

    out = []
    for point in (fmpy_point, bare_point, host_point, hot_point):
        for _ in range(WARM_UP):
            point()
            k += 1
        best = float("inf")
        for _ in range(3):
            start = time.perf_counter()
            for _ in range(calls):
                point()
                k += 1
            best = min(best, (time.perf_counter() - start) / calls)
        out.append(best * 1e6)
    fmu.terminate()
    fmu.freeInstance()
    return tuple(out)


C_TOOL = Path(__file__).parent / "c" / "fmi_point_cost.c"
_CODES = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}


def _spec(path: Path, folder: Path, params: dict) -> list[str]:
    """fmi_point_cost's FMI 2.0 SPEC of the FMU ``path`` (extracted into ``folder``) with ``params``."""
    from fmpy import read_model_description

    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    ins = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    values = []
    for name, value in params.items():
        var = by_name[name]
        text = str(int(value)) if var.type in ("Integer", "Boolean") else repr(float(value)) if var.type == "Real" \
            else str(value)
        values.append(f"{_CODES[var.type]}:{var.valueReference}={text}")
    ident = md.coSimulation.modelIdentifier
    return ["2", str(folder / "binaries" / "linux64" / f"{ident}.so"), md.guid, (folder / "resources").as_uri(),
            ",".join(map(str, ins)), ",".join(map(str, outs)), ";".join(values) or "-"]


def c_point_us(paths: dict[str, Path], folder: Path, params: dict, h: float, calls: int) -> dict[str, float]:
    """{kind: us} of one communication point of each kind's FMU timed in C, side by side
    (bench/c/fmi_point_cost.c, compiled here: no Python host, no ctypes; the Python FMU runs its
    embedded interpreter)."""
    import subprocess

    folder.mkdir(parents=True, exist_ok=True)
    tool = folder / "fmi_point_cost"
    subprocess.run(["cc", "-std=c99", "-O2", "-o", str(tool), str(C_TOOL), "-ldl"], check=True)
    kinds = list(paths)
    args = [str(tool), str(10 * calls), repr(h)]
    for kind in kinds:
        args += _spec(paths[kind], folder / kind, params)
    first, second = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
    return {kinds[0]: float(first), kinds[1]: float(second)}


def main(argv: list[str] | None = None) -> int:
    from fmu_src.standalone_build import build_standalone_fmus
    from wheelrail import run_scenario
    from wheelrail.cosim.component import InputMode
    from wheelrail.host.cache import ensure_fmus
    from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
    from wheelrail.io.scenario_files import builtin

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-fig7c", help="built-in (default paper-fig7c)")
    parser.add_argument("--calls", type=int, default=3000, help="communication points timed per FMU (default 3000)")
    parser.add_argument("--repeat", type=int, default=2, help="runs of the scenario per kind, best kept (default 2)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    s = builtin(args.scenario)
    with tempfile.TemporaryDirectory(prefix="bench_standalone_") as tmp:
        pairs = {"python": ensure_fmus(s), "standalone": build_standalone_fmus(s, Path(tmp, "standalone"))}
        params = {"Track": track_parameters(s, InputMode.SAMPLE), "Vehicle": vehicle_parameters(s, InputMode.SAMPLE)}
        inputs = {"Track": s.P0, "Vehicle": 1e-4}  # a wheel load [N]; a rail displacement [m]
        costs: dict[str, dict[str, list[float]]] = {}
        print(f"FMI per step (set input + doStep + get outputs), {args.scenario}, best of 3 x {args.calls} [us]:")
        print(f"{'FMU':8} {'calls':6} {'python':>8} {'standalone':>11} {'ratio':>6}")
        for i, name in enumerate(("Track", "Vehicle", "pair")):
            for kind, pair in pairs.items():
                if name == "pair":
                    costs[kind][name] = [a + b for a, b in zip(costs[kind]["Track"], costs[kind]["Vehicle"])]
                else:
                    costs.setdefault(kind, {})[name] = list(call_us(pair[i], Path(tmp, kind, name), params[name],
                                                                    inputs[name], s.run.step, args.calls))
            if name != "pair":
                c_cost = c_point_us({k: p[i] for k, p in pairs.items()}, Path(tmp, "c", name), params[name],
                                    s.run.step, args.calls)
                for kind in pairs:
                    costs[kind][name].append(c_cost[kind])
            for j, calls in enumerate(("fmpy", "ctypes", "bare", "host", "C")):
                py, sa = costs["python"][name][j], costs["standalone"][name][j]
                print(f"{name:8} {calls:6} {py:8.2f} {sa:11.2f} {py / sa:6.1f}", flush=True)
        walls: dict[str, float] = {}
        for kind, pair in (*pairs.items(), ("direct", None)):
            best = float("inf")
            for _ in range(args.repeat):
                if pair is None:
                    result = run_scenario(s, backend="direct").result
                else:
                    result = run_scenario(s, backend="fmu", fmus=kind, fmu_dir=pair[0].parent).result
                best = min(best, result.wall_s)
            walls[kind] = best
        print(f"\n{args.scenario} through wheelrail's master ({int(round(s.run.tend / s.run.step))} steps, "
              f"best of {args.repeat}): python pair {walls['python']:.3f} s, standalone pair "
              f"{walls['standalone']:.3f} s (x{walls['python'] / walls['standalone']:.2f}), "
              f"direct {walls['direct']:.3f} s")
        if args.json:
            args.json.write_text(json.dumps({"scenario": args.scenario, "fmi_us": costs, "wall_s": walls}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
