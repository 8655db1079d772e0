"""The FMU backend (Track.fmu + Vehicle.fmu through fmpy) against the in-process backend.

Both run the same physics through the same coupling code; FMI only moves doubles, so the
results must agree to 1e-9 relative (in practice they are identical)."""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

CASES = ("paper-fig7a", "paper-fig7b", "paper-fig7c", "paper-fig8a", "paper-fig8b", "paper-fig8c")


def assert_same(a, b, scale_w: float, scale_P: float) -> None:
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=0)
    assert np.max(np.abs(a.w0 - b.w0)) <= 1e-9 * scale_w
    assert np.max(np.abs(a.w - b.w)) <= 1e-9 * scale_w
    assert np.max(np.abs(a.P - b.P)) <= 1e-9 * scale_P
    np.testing.assert_array_equal(a.iterations, b.iterations)


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("coupling", ["iterate", "loop-solve"])
def test_fmu_equals_direct_on_builtins(fmu_dir, name, coupling):
    # the corrugation starts at 0.2 s: run the c cases past it
    tend = 0.25 if name.endswith("c") else 0.05
    s = builtin(name).replace(coupling=coupling, tend=tend)
    fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    assert_same(fmu, direct, s.w_static, s.P0)


@pytest.mark.parametrize(
    "changes",
    [
        {"initial": "static", "gravity": "each"},
        {"initial": "static", "contact": "linear"},
        {"ordering": "jacobi"},
        {"update": "aitken"},
    ],
)
def test_fmu_equals_direct_on_variants(fmu_dir, changes):
    s = builtin("paper-fig8c").replace(tend=0.22, **changes)
    fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    assert_same(fmu, direct, s.w_static, s.P0)


def test_fmu_equals_direct_for_other_chain_lengths(fmu_build):
    for m, k, c in (((1125.0,), (), ()), ((1125.0, 500.0, 2000.0, 6875.0), (6.3e6, 2e6, 390e3), (1e3, 2e3, 2e4))):
        s = builtin("paper-fig8b").replace(m=list(m), k=list(k), c_vehicle=list(c), tend=0.03)
        fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_build(len(m)).folder).result
        direct = run_scenario(s, backend="direct").result
        assert_same(fmu, direct, s.w_static, s.P0)
