"""The batch engine on another array module: CuPy on a GPU (skipped without one), and the
same code path on the CPU through a stand-in for CuPy (numpy's functions under another
module object, so every "not numpy" branch runs: reductions by sum instead of per-case BLAS
dots, host copies).  Off the numpy path the rounding differs, so the results agree with the
direct backend to the tolerance docs/performance.md derives, not to the bit."""
from __future__ import annotations

import types

import numpy as np
import pytest

import wheelrail
from wheelrail.cosim.batch.device import gpu_available
from wheelrail.io.results import summary
from wheelrail.run import run_batch, run_scenario

#: Off the numpy path: relative to each series' largest magnitude (docs/performance.md).
TOL = 1e-8

ROWS = [dict(v=60.0), dict(v=120.0, wavelength=0.2, e=1e-3), dict(v=200.0, wavelength=0.5, e=2e-3, contact="linear"),
        dict(v=100.0, initial="static", gravity="each")]


def numpy_standin():
    """A module object with numpy's functions that is not numpy."""
    return types.SimpleNamespace(**{k: getattr(np, k) for k in dir(np) if not k.startswith("__")})


def check(outcomes, scenarios):
    for s, o in zip(scenarios, outcomes):
        ref = run_scenario(s, backend="direct").result
        m = summary(s, ref)
        assert o.status == m["status"]
        for key in ("w0", "P", "u_rail", "w"):
            a, b = getattr(o.result, key), getattr(ref, key)
            assert np.abs(a - b).max() <= TOL * np.abs(b).max(), key
        assert abs(o.metrics["P_max"] - m["P_max"]) <= TOL * m["P_max"]
        assert abs(o.metrics["iterations_mean"] - m["iterations_mean"]) <= 0.01 * m["iterations_mean"]


def scenarios(base: str):
    s0 = wheelrail.builtin(base).replace(tend=0.06, x_z1=1.0)
    return [s0.replace(**r) for r in ROWS]


@pytest.mark.parametrize("base", ["paper-fig8c", "paper-fig8c-dynamic"])
def test_the_array_module_path_agrees_with_direct(base):
    cases = scenarios(base)
    check(run_batch(cases, series=range(len(cases)), xp=numpy_standin()), cases)


@pytest.mark.skipif(not gpu_available(), reason="no CuPy or no GPU here")
def test_gpu_agrees_with_direct():
    cases = scenarios("paper-fig8c-dynamic")
    check(run_batch(cases, series=range(len(cases)), device="gpu"), cases)
