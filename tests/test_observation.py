"""Deflection and bending moment at fixed track positions (fixed-frame wavenumber modes).

References independent of the method: the moving-frame residues alpha(Omega; v, xi) and the
k^2-moment line (track_model.offset_receptance), Hetényi's closed form (1946), and the moving-
frame step response under the load by FFT (green.step_response_ewm, Kausel & Roësset 1992).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from track_model.green import step_response_ewm
from track_model.observation import RingGrid, observe
from track_model.offset_receptance import alpha_offset, deflection_line, moment_line
from track_model.params import TrackParams
from track_model.receptance import alpha0, foundation_wavenumber

TABLE1 = TrackParams()
P0 = 98.1e3  # N, the paper's static wheel load


def test_steady_trace_is_the_moving_deflection_and_moment_line():
    v, t = 100.0, np.linspace(0.0, 0.4, 201)
    x = np.array([20.0, 25.0])
    res = observe(TABLE1, v, [0.0], t, np.full((t.size, 1), P0), x)
    xi = x[None, :] - v * t[:, None]
    w_ref, M_ref = P0 * deflection_line(TABLE1, v, xi), P0 * moment_line(TABLE1, v, xi)
    # w: the static part is exact, the dynamic remainder decays like k^-6: 1e-7 (measured 2e-8)
    assert np.abs(res.w - w_ref).max() <= 1e-7 * np.abs(w_ref).max()
    # M: the truncation bound rho v^2 P/(3 pi EI k_max^3) of the module docstring, x 2 margin
    k_max = 25.0 * foundation_wavenumber(TABLE1)
    bound = TABLE1.rho * v**2 * P0 / (3 * math.pi * TABLE1.EI * k_max**3)
    assert np.abs(res.M - M_ref).max() <= 2.0 * bound
    assert np.abs(res.M - M_ref).max() <= 1e-5 * np.abs(M_ref).max()


def test_from_rest_a_slow_load_settles_onto_the_line():
    # constant P: the modal steps are exact for any h, so h = 2 ms; the start-up transient decays
    # like e^{-gamma t} (every mode has Re mu = -gamma = -13 1/s): e^{-13} ~ 2e-6 after 1 s; 2e-5
    # (measured 2e-7)
    v, h = 20.0, 2e-3
    t = np.arange(801) * h
    x = np.array([25.0, 28.0])  # passed at t = 1.25 s and 1.4 s
    res = observe(TABLE1, v, [0.0], t, np.full((t.size, 1), P0), x, preload=False,
                  grid=RingGrid(length=400.0, k_max_beta=15.0))
    late = t >= 1.0
    w_ref = P0 * deflection_line(TABLE1, v, x[None, :] - v * t[late, None])
    assert np.abs(res.w[late] - w_ref).max() <= 2e-5 * np.abs(w_ref).max()
    assert np.abs(res.w[late]).max() == pytest.approx(P0 * alpha0(TABLE1, v), rel=1e-3)


def test_uneven_steps_are_exact_for_a_constant_load():
    """The modal step is exact for a constant load whatever h: the same bound as with even steps
    on steps of 0.5-3 ms in random order (each distinct h gets its own step coefficients);
    progress reports every step once."""
    v = 20.0
    rng = np.random.default_rng(7)
    t = np.concatenate(([0.0], np.cumsum(rng.uniform(0.5e-3, 3e-3, 900))))
    x = np.array([25.0, 28.0])
    seen = []
    res = observe(TABLE1, v, [0.0], t, np.full((t.size, 1), P0), x, preload=False,
                  grid=RingGrid(length=400.0, k_max_beta=15.0), progress=seen.append)
    late = t >= 1.0
    w_ref = P0 * deflection_line(TABLE1, v, x[None, :] - v * t[late, None])
    assert np.abs(res.w[late] - w_ref).max() <= 2e-5 * np.abs(w_ref).max()
    assert sum(seen) == t.size - 1


def test_hetenyi_static_load():
    # G_P = 0, c = 0 and v = 1 cm/s: Hetényi's problem up to rho v^2 terms (~1e-9); 1e-6
    params = TrackParams(G_P=0.0, c=0.0)
    b = foundation_wavenumber(params)
    x = np.linspace(-8.0, 8.0, 33)
    res = observe(params, 0.01, [0.0], [0.0, 0.5], np.full((2, 1), P0), x, grid=RingGrid(200.0))
    ax = np.abs(x)
    w_ref = P0 * b / (2 * params.K0) * np.exp(-b * ax) * (np.cos(b * ax) + np.sin(b * ax))
    M_ref = P0 / (4 * b) * np.exp(-b * ax) * (np.cos(b * ax) - np.sin(b * ax))
    np.testing.assert_allclose(res.w[0], w_ref, rtol=0, atol=1e-6 * w_ref.max())
    np.testing.assert_allclose(res.M[0], M_ref, rtol=0, atol=1e-6 * M_ref.max())
    assert res.w[0, 16] == pytest.approx(P0 * b / (2 * params.K0), rel=1e-6)
    assert res.M[0, 16] == pytest.approx(P0 / (4 * b), rel=1e-6)


def test_sudden_load_matches_the_moving_frame_step_response():
    """A load applied at t = 0 to the rail at rest: w(x_obs, t*) at the instant t* = x_obs/v
    the load is over x_obs is P s(t*), s = int h from the moving-frame FFT.  1e-6 alpha0 P
    (measured 8e-8 with a 2000 m ring; 2e-6 with 1000 m, where waves come round)."""
    v, h = 100.0, 1e-4
    ts, s = step_response_ewm(TABLE1, v, 0.6, 6001)
    idx = np.array([50, 300, 1000, 2000])
    t = np.arange(2001) * h
    res = observe(TABLE1, v, [0.0], t, np.ones((t.size, 1)), v * ts[idx], preload=False)
    got = res.w[np.round(ts[idx] / h).astype(int), np.arange(idx.size)]
    assert np.abs(got - s[idx]).max() <= 1e-6 * alpha0(TABLE1, v)


def test_harmonic_moving_load_traces_the_harmonic_receptance():
    """P = sin(Omega t) from rest: after the transient (e^{-13 x 1} ~ 2e-6) the deflection at a
    fixed point is Im(alpha(Omega; v, x - v t) e^{i Omega t}), alpha by residues.  1e-4 of
    |alpha(Omega; v, 0)|: the first-order hold of sin misses ~(Omega h)^2/12 = 2e-5 (measured
    2.1e-5)."""
    v, Om, h = 100.0, 2 * math.pi * 25.0, 1e-4
    t = np.arange(12001) * h
    x = np.array([110.0, 115.0])
    res = observe(TABLE1, v, [0.0], t, np.sin(Om * t)[:, None], x, preload=False,
                  grid=RingGrid(length=500.0, k_max_beta=12.0))
    late = t >= 1.0
    ref = (alpha_offset(TABLE1, v, x[None, :] - v * t[late, None], Om)
           * np.exp(1j * Om * t[late, None])).imag
    assert np.abs(res.w[late] - ref).max() <= 1e-4 * abs(complex(alpha_offset(TABLE1, v, 0.0, Om)))


def test_two_contacts_superpose():
    v, t = 100.0, np.linspace(0.0, 0.1, 51)
    P = np.c_[P0 * (1 + 0.1 * np.sin(90 * t)), 0.8 * P0 * np.ones(t.size)]
    x = np.array([3.0, 6.0])
    both = observe(TABLE1, v, [0.0, 2.5], t, P, x, preload=False, grid=RingGrid(400.0, 15.0))
    one = observe(TABLE1, v, [0.0], t, P[:, :1], x, preload=False, grid=RingGrid(400.0, 15.0))
    # contact 2 alone is contact 1 shifted back by 2.5 m: observe it 2.5 m further ahead
    two = observe(TABLE1, v, [0.0], t, P[:, 1:], x + 2.5, preload=False, grid=RingGrid(400.0, 15.0))
    # linear and translation invariant (a ring is too, for any shift): round-off, measured 3e-16 to
    # 8e-16 on three BLAS kernels (Haswell, Sandybridge, Nehalem)
    np.testing.assert_allclose(both.w, one.w + two.w, rtol=0, atol=1e-12 * np.abs(both.w).max())
    np.testing.assert_allclose(both.M, one.M + two.M, rtol=0, atol=1e-12 * np.abs(both.M).max())


def test_validation():
    t = np.linspace(0.0, 0.01, 3)
    P = np.ones((3, 1))
    with pytest.raises(ValueError, match="`t`"):
        observe(TABLE1, 100.0, [0.0], t[::-1], P, [0.0])
    with pytest.raises(ValueError, match="`P`"):
        observe(TABLE1, 100.0, [0.0], t, np.ones((3, 2)), [0.0])
    with pytest.raises(ValueError, match="`x_obs`"):
        observe(TABLE1, 100.0, [0.0], t, P, [math.inf])
    with pytest.raises(ValueError, match="`length`"):
        observe(TABLE1, 100.0, [0.0], t, P, [300.0], grid=RingGrid(length=1000.0))
    with pytest.raises(ValueError, match="`length`"):
        RingGrid(length=-1.0)
    with pytest.raises(ValueError, match="`k_max_beta`"):
        RingGrid(k_max_beta=0.0)
