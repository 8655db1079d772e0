"""The discrete track's built-ins, run as shipped, against the independent finite-element track
with the same 48 elements per bay (tests/discrete_builtin_support.py): every target of issue 22's
"Accuracy and speed to reach" for the sleeper-passing steady state (each wheel) and, for
sleepers-wheel-v50 and -v50-midspan, the transient over the first 0.06 s.  The bounds are the
issue's (discrete_builtin_support.Targets); the measured values are in docs/discrete-track.md
(`python bench/bench_discrete_builtins.py`, which also runs the FE at half its step).  About 25 s
a built-in, 3 min in all: `-m slow`."""
from __future__ import annotations

import numpy as np
import pytest

from discrete_builtin_support import FE_STEP, NAMES, TRANSIENT_NAMES, checks, run_builtin, run_fe, steady, transient

threadpoolctl = pytest.importorskip("threadpoolctl")


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_builtin_against_the_finite_element_track(name):
    with threadpoolctl.threadpool_limits(1):
        s, model = run_builtin(name)
        fe = run_fe(s, FE_STEP)
    rows = checks(s, model, (fe, FE_STEP))
    assert len(rows) == s.n_contacts * 7 + (4 if name in TRANSIENT_NAMES else 0)
    missed = [(c.wheel, c.quantity, c.measured, c.target) for c in rows if not c.met]
    assert not missed, missed


def test_the_measures_on_a_known_signal():
    """A bay-periodic P with known harmonics after a decaying start, sampled at 1e-5 s: the steady
    measures read the harmonics exactly from every sample (whole bays: they fall on FFT bins), the
    extremes at the 2e-5 s grid (every second sample, t = 2e-5, 4e-5, ...), as the transient's."""
    v, d, h = 50.0, 0.6, 1e-5
    t = h * np.arange(1, 20001)
    phase = 2.0 * np.pi * v * t / d
    P = 1e5 + 900.0 * np.cos(phase + 0.3) + 400.0 * np.sin(2.0 * phase) + 50.0 * np.cos(3.0 * phase - 1.0)
    P += 3000.0 * np.exp(-t / 0.004) * np.sin(2.0 * np.pi * 70.0 * t)
    m = steady(P, v, d, h, every=2)
    assert m["mean"] == pytest.approx(1e5, rel=1e-12)
    for n, amp in ((1, 900.0), (2, 400.0), (3, 50.0)):
        assert m[f"harmonic {n}"] == pytest.approx(amp, rel=1e-9)
    grid = P[1::2][-3600:]
    assert (m["max"], m["min"], m["p2p"]) == (grid.max(), grid.min(), grid.max() - grid.min())
    tr = transient(P, h, every=2)
    i = int(np.argmax(P[1:6000:2]))
    assert tr["max"] == P[1 + 2 * i] and tr["t_max"] == pytest.approx(t[1 + 2 * i], abs=1e-15)
