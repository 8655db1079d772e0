"""The discrete track's sleeper-passing steady state against the independent finite-element track.

A 600 kg wheel under 100 kN (Hertz C_H = 98.92e9 N/m^1.5, smooth rail) at v [m/s], started from
static equilibrium above a sleeper, 0.2 s.  The model (track_model.discrete: ring of 200 bays,
12 elements per bay, modes to 60 kHz, h = 2e-5 s) against tests/reference/discrete_fe_newmark.py
(96 m beam, 12 elements per bay, absorbing ends, Newmark at h = 1e-5 s).  Over the last 6 bays:
P's mean, the amplitudes of its harmonics at n v/d (n = 1, 2, 3), its maximum, minimum and
peak-to-peak.  Usage: python bench/bench_discrete_steady.py [v ...]   (about a minute per speed)
"""
from __future__ import annotations

import sys
import time

import numpy as np

from tests.reference.discrete_fe_newmark import FETrack, FEWheelTrack
from tests.test_discrete_moving import C_H, M_WHEEL, P0, _wheel_run
from track_model.discrete.modal import ring_modes
from track_model.discrete.moving import DiscreteMovingResponse
from track_model.discrete.params import DiscreteTrackParams

H, H_REF, T, BAYS = 2e-5, 1e-5, 0.2, 6


def summary(P: np.ndarray, v: float, d: float) -> dict[str, float]:
    per = round(d / (v * H))
    last = P[-BAYS * per:]
    spectrum = np.fft.rfft(last) / last.size * 2.0
    out = {"mean": last.mean(), "max": last.max(), "min": last.min(), "p2p": np.ptp(last)}
    out.update({f"harmonic {n}": abs(spectrum[BAYS * n]) for n in (1, 2, 3)})
    return out


def main(speeds: list[float]) -> None:
    p = DiscreteTrackParams()
    t = FETrack(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.k_p, p.c_p, p.m_s,
                p.k_b, p.c_b, n_bays=160, n_el=12, absorb=24.0)
    fe = FEWheelTrack(t, H_REF)
    modes = ring_modes(p, 200, 12, 60e3)
    for v in speeds:
        t0 = time.perf_counter()
        model = _wheel_run(DiscreteMovingResponse(modes, v, 0.0), H, round(T / H))
        ref = fe.run(80 * p.d, v, M_WHEEL, P0, C_H, round(T / H_REF))[1::2]
        a, b = summary(model, v, p.d), summary(ref, v, p.d)
        print(f"v = {v} m/s ({time.perf_counter() - t0:.0f} s)")
        for key in a:
            scale = P0 if key in ("mean", "max", "min") else b[key]
            diff = (a[key] - b[key]) / scale
            print(f"  {key:11s} model {a[key]:12.3f} N  FE {b[key]:12.3f} N  difference {diff:+.2e}"
                  f" of {'P' if scale == P0 else 'FE'}")


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [50.0])
