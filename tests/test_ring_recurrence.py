"""The rail gauges' compiled mode recurrence (wheelrail/io/native/ring_recurrence.c) against the
numpy loop it mirrors (track_model.observation.ModalRing.outputs), against the closed-form steady
lines, and under AddressSanitizer + UndefinedBehaviorSanitizer in a process without Python.

Tolerance 1e-12 of the largest output: both loops make the same operations on the same
coefficients in the same order except the sums over the modes (numpy's BLAS against four
partial sums per chunk) and the exact phase every PHASE_REFRESH samples (numpy's complex exp
against libm's cos/sin, 1 ulp); a sum of N ~ 600-5000 terms of like size rounds to ~N eps of its
largest term, 1e-13 here (measured 3e-15 .. 3e-14).
"""
from __future__ import annotations

import logging
import subprocess
from pathlib import Path

import numpy as np
import pytest

import wheelrail.io.ring_recurrence as rr
from native_support import NO_COMPILER, compile_sanitized, without_compiler
from track_model.observation import PHASE_REFRESH, ModalRing, RingGrid, observe
from track_model.offset_receptance import deflection_line, moment_line
from track_model.params import TrackParams

TABLE1 = TrackParams()
GRID = RingGrid(length=400.0, k_max_beta=15.0)  # ~600 modes: a small ring, every code path
P0 = 98.1e3


def history(n_t: int, n_c: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Uneven steps (three sizes, and t's own rounding), forces with two tones per contact."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(np.r_[0.0, rng.choice([8e-5, 5e-5, 1.1e-4], size=n_t - 1)])
    tone = 1 + 0.1 * np.sin(2 * np.pi * 90 * t)[:, None] + 0.05 * np.cos(2 * np.pi * 700 * t)[:, None]
    return t, P0 * tone * (1.0 + 0.2 * np.arange(n_c))


@pytest.fixture(scope="module")
def compiled():
    recurrence = rr.compiled_recurrence()
    if recurrence is None:
        pytest.skip("no C compiler: the gauges take numpy's loop")
    return recurrence


@pytest.mark.parametrize("preload, n_c, x_obs", [(True, 1, [20.0]), (False, 3, [18.0, 22.5, 30.0]),
                                                  (True, 2, [25.0, 26.0])])
def test_the_compiled_loop_gives_the_numpy_loop(compiled, monkeypatch, preload, n_c, x_obs) -> None:
    monkeypatch.setattr(rr, "BLOCK", 333)  # several calls, boundaries off the phase refresh
    t, P = history(2 * PHASE_REFRESH + 211, n_c)
    ring = ModalRing(TABLE1, 100.0, 2.5 * np.arange(n_c), np.asarray(x_obs), GRID)
    s0 = ring.initial(P[0], preload)
    seen_np, seen_c = [], []
    ref = ring.outputs(t, P, s0, seen_np.append)
    got = compiled(ring, t, P, s0, seen_c.append)
    assert got.shape == ref.shape == (t.size, 2 * len(x_obs))
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    assert sum(seen_c) == sum(seen_np) == t.size - 1 and len(seen_c) == 4
    assert np.array_equal(s0, ring.initial(P[0], preload))  # the caller's state is not stepped


def test_the_compiled_loop_follows_the_steady_lines(compiled) -> None:
    # the closed-form check of tests/test_observation.py, on the full default ring
    v, t = 100.0, np.linspace(0.0, 0.4, 201)
    x = np.array([20.0, 25.0])
    res = observe(TABLE1, v, [0.0], t, np.full((t.size, 1), P0), x, recurrence=compiled)
    xi = x[None, :] - v * t[:, None]
    w_ref, M_ref = P0 * deflection_line(TABLE1, v, xi), P0 * moment_line(TABLE1, v, xi)
    assert np.abs(res.w - w_ref).max() <= 1e-7 * np.abs(w_ref).max()
    assert np.abs(res.M - M_ref).max() <= 1e-5 * np.abs(M_ref).max()


def test_the_gauges_use_the_compiled_loop(compiled, monkeypatch) -> None:
    from wheelrail.io import gauges as gauges_module
    from wheelrail.io.scenario_files import builtin

    calls = []

    def spy(*args):
        calls.append(1)
        return compiled(*args)

    monkeypatch.setattr(gauges_module, "compiled_recurrence", lambda: spy)
    scenario = builtin("bogie-fig8c-dynamic").replace(tend=0.01)
    t = np.arange(126) * 8e-5
    result = type("R", (), {"t": t, "P": np.full((2, t.size), P0)})()
    series = gauges_module.gauges(scenario, result)
    assert calls == [1] and series.w.shape == (len(scenario.run.x_obs), t.size)


def test_without_a_compiler_the_gauges_take_numpys_loop(caplog) -> None:
    with without_compiler(rr), caplog.at_level(logging.WARNING, logger=rr.__name__):
        assert rr.compiled_recurrence() is None
        assert rr.compiled_recurrence() is None
        with pytest.raises(RuntimeError, match="unavailable"):
            rr.compiled_outputs(None, None, None, None)  # type: ignore[arg-type]
    assert [r.getMessage() for r in caplog.records].count(
        f"rail gauges: the compiled recurrence is unavailable ({NO_COMPILER}); stepping the modes in numpy") == 1


def test_the_loop_under_the_sanitizers_without_python(tmp_path: Path) -> None:
    host = Path(__file__).parent / "c_host" / "ring_host.c"
    exe = compile_sanitized([host, rr.SOURCE_DIR / "ring_recurrence.c", "-lm"], tmp_path / "ring_host", ("-O3",))
    t, P = history(PHASE_REFRESH + 100, 2, seed=7)
    ring = ModalRing(TABLE1, 100.0, [0.0, 2.5], np.array([20.0, 21.0]), GRID)
    s0 = ring.initial(P[0], True)
    arrays = rr.layout(ring, t, P, s0)
    header = np.array([ring.lam.size, 2, 4, arrays["coef"].shape[0], t.size, PHASE_REFRESH], dtype=np.int64)
    names = ("Ea_re", "Ea_im", "coef", "lam_im", "W_re", "W_im", "WK_re", "WK_im", "state", "P", "t", "step_of")
    (tmp_path / "in.bin").write_bytes(header.tobytes() + b"".join(arrays[n].tobytes() for n in names))
    run = subprocess.run([str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin"), "97"],
                         capture_output=True, text=True, timeout=120, env={"ASAN_OPTIONS": "detect_leaks=1"})
    assert run.returncode == 0 and "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, run.stderr
    got = np.fromfile(tmp_path / "out.bin").reshape(t.size, 4)
    ref = ring.outputs(t, P, s0, None)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
