"""The discrete track's sleeper-passing steady state against the independent finite-element track.

A 600 kg wheel under 100 kN (Hertz C_H = 98.92e9 N/m^1.5, smooth rail) at v [m/s], started from
static equilibrium above a sleeper, 0.2 s.  The model (track_model.discrete: ring of 200 bays,
12 elements per bay, modes to 60 kHz, h = 2e-5 s) against tests/reference/discrete_fe_newmark.py
(96 m beam, 12 elements per bay, absorbing ends, Newmark at h = 1e-5 s).  Over the last 6 bays:
P's mean, the amplitudes of its harmonics at n v/d (n = 1, 2, 3), its maximum, minimum and
peak-to-peak; and over the first 0.06 s (the transient from static equilibrium) P's extremes
and their times.  Usage: python bench/bench_discrete_steady.py [--x0 S] [v ...]   (S: the start
in m past a sleeper, default 0; about a minute per speed)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repository: tests.reference

from tests.reference.discrete_fe_newmark import FETrack, FEWheelTrack  # noqa: E402
from tests.test_discrete_moving import C_H, M_WHEEL, P0, _wheel_run  # noqa: E402
from track_model.discrete.modal import ring_modes  # noqa: E402
from track_model.discrete.moving import DiscreteMovingResponse  # noqa: E402
from track_model.discrete.params import DiscreteTrackParams  # noqa: E402

H, H_REF, T, BAYS, T_TRANSIENT = 2e-5, 1e-5, 0.2, 6, 0.06


def summary(P: np.ndarray, v: float, d: float) -> dict[str, float]:
    per = round(d / (v * H))
    last = P[-BAYS * per:]
    spectrum = np.fft.rfft(last) / last.size * 2.0
    out = {"mean": last.mean(), "max": last.max(), "min": last.min(), "p2p": np.ptp(last)}
    out.update({f"harmonic {n}": abs(spectrum[BAYS * n]) for n in (1, 2, 3)})
    return out


def transient(P: np.ndarray) -> dict[str, float]:
    first = P[:round(T_TRANSIENT / H)]
    i, j = int(np.argmax(first)), int(np.argmin(first))
    return {"max": first[i], "t_max": (i + 1) * H, "min": first[j], "t_min": (j + 1) * H}


def main(speeds: list[float], x0: float) -> None:
    p = DiscreteTrackParams()
    t = FETrack(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.k_p, p.c_p, p.m_s,
                p.k_b, p.c_b, n_bays=160, n_el=12, absorb=24.0)
    fe = FEWheelTrack(t, H_REF)
    modes = ring_modes(p, 200, 12, 60e3)
    for v in speeds:
        t0 = time.perf_counter()
        model = _wheel_run(DiscreteMovingResponse(modes, v, x0), H, round(T / H))
        ref = fe.run(80 * p.d + x0, v, M_WHEEL, P0, C_H, round(T / H_REF))[1::2]
        a, b = summary(model, v, p.d), summary(ref, v, p.d)
        print(f"v = {v} m/s, x0 = {x0} m ({time.perf_counter() - t0:.0f} s)")
        ta, tb = transient(model), transient(ref)
        print(f"  transient   max {ta['max']:.1f} N at {ta['t_max'] * 1e3:.2f} ms (FE {tb['max']:.1f} N at "
              f"{tb['t_max'] * 1e3:.2f} ms), min {ta['min']:.1f} N at {ta['t_min'] * 1e3:.2f} ms (FE "
              f"{tb['min']:.1f} N at {tb['t_min'] * 1e3:.2f} ms)")
        for key in a:
            scale = P0 if key in ("mean", "max", "min") else b[key]
            diff = (a[key] - b[key]) / scale
            print(f"  {key:11s} model {a[key]:12.3f} N  FE {b[key]:12.3f} N  difference {diff:+.2e}"
                  f" of {'P' if scale == P0 else 'FE'}")


if __name__ == "__main__":
    args = sys.argv[1:]
    start = 0.0
    if args[:1] == ["--x0"]:
        start, args = float(args[1]), args[2:]
    main([float(x) for x in args] or [50.0], start)
