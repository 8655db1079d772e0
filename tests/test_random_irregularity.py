"""Random profiles: the variance convention, the Welch spectrum per octave, the band limits,
bit-for-bit reproducibility, independence of seeds, the resolution check and validation.

Statistics used below (derived here, checked against the construction's own wavenumbers).
For z = sum_j a_j cos(theta_j), theta_j = Omega_j x + phi_j with independent uniform phases,
the sample mean of a term cos(Omega x + psi) over N points x_n = n dx is Re(e^{i psi} D(Omega)),
D(Omega) = (1/N) sum_n e^{i Omega x_n}, with variance |D|^2 / 2.  Expanding z^2 and z1 z2 into
such terms (all with different phase combinations, hence uncorrelated):

    M = mean z^2:  E = sum a_j^2/2,
        Var = sum_j a_j^4/8 |D(2 W_j)|^2 + sum_{i<j} a_i^2 a_j^2/2 (|D(W_i - W_j)|^2 + |D(W_i + W_j)|^2)
    C = mean z1 z2 (independent seeds):  E = 0,
        Var = sum_{i,j} a_i^2 b_j^2 / 8 (|D(W_i - W'_j)|^2 + |D(W_i + W'_j)|^2).

The stratified wavenumbers add a second, independent scatter: sum a_j^2/2 = sum S(W_j) dW_j
with W_j uniform in bin j has mean integral_band S dW (exactly) and variance
sum_j (dW_j int_bin S^2 - (int_bin S)^2).
"""
from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from track_model.random_irregularity import (
    DEFAULT_PER_OCTAVE,
    GriddedIrregularity,
    RandomIrregularity,
    _cos_turns,
    check_resolution,
)
from track_model.spectra import get_spectrum

DX = 0.25  # sample spacing [m]: Nyquist 2 cycles/m, twice the band's top (1 cycle/m)
LENGTH = 24_000.0  # [m]: 200 longest wavelengths; 5 Welch segments of 4800 m (9 with overlap)
SEEDS = range(6)  # six independent realisations; band ratios are averaged over them
SEGMENT = 4800.0  # Welch segment [m]: 40 lines of resolution in the lowest octave
N_SIGMA = 4.0  # two-sided 4 sigma: a false alarm of 6e-5 per comparison for Gaussian scatter

REPO = Path(__file__).resolve().parents[1]


def _d2(omega: np.ndarray, n: int, dx: float) -> np.ndarray:
    """|D(Omega)|^2 = (sin(N Omega dx/2) / (N sin(Omega dx/2)))^2, the kernel of an N-point mean
    (1 at Omega = 0; the 2 Omega_j stay below the first alias 2 pi/dx = 25 rad/m)."""
    h = 0.5 * omega * dx
    den = n * np.sin(h)
    safe = np.where(den == 0.0, 1.0, den)
    return np.where(den == 0.0, 1.0, (np.sin(n * h) / safe) ** 2)


def _bin_integrals(spec, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int_bin S and int_bin S^2 per bin by 16-point Gauss-Legendre (relative error < 1e-12 on
    bins of 1.6-3 % relative width; only used for a standard deviation)."""
    gx, gw = np.polynomial.legendre.leggauss(16)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
    s = spec.density(mid[:, None] + half[:, None] * gx)
    return (s * gw).sum(axis=1) * half, (s * s * gw).sum(axis=1) * half


@pytest.fixture(scope="module")
def realisations():
    x = np.arange(0.0, LENGTH, DX)
    profiles = [RandomIrregularity("fra-4", seed) for seed in SEEDS]
    return x, profiles, [p.values(x) for p in profiles]


# --- (a) the variance convention -----------------------------------------------------------------
def test_long_realisation_variance_equals_the_band_integral(realisations):
    x, profiles, zs = realisations
    spec = get_spectrum("fra-4")
    band = spec.variance(2 * math.pi / 120, 2 * math.pi)
    n = x.size
    total_var = 0.0
    for prof, z in zip(profiles, zs):
        a2, w = prof.amplitudes**2, prof.wavenumbers
        var_phase = np.sum(a2 * a2 / 8 * _d2(2 * w, n, DX))
        pairs = np.outer(a2, a2) / 2 * (_d2(w[:, None] - w[None, :], n, DX) + _d2(w[:, None] + w[None, :], n, DX))
        var_phase += np.sum(np.triu(pairs, 1))
        i1, i2 = _bin_integrals(spec, prof.bin_edges)
        var_jitter = np.sum(np.diff(prof.bin_edges) * i2 - i1 * i1)
        sigma = math.sqrt(var_phase + var_jitter)
        mean_square = float(np.mean(z * z))
        # each realisation, within N_SIGMA of its own derived scatter (~1-2 % of the variance)
        assert abs(mean_square - band) < N_SIGMA * sigma, (mean_square / band, sigma / band)
        # and the construction itself: sum a^2/2 is the band integral within the jitter scatter
        assert abs(prof.variance - band) < N_SIGMA * math.sqrt(var_jitter)
        total_var += var_phase + var_jitter
    # the average over the seeds: ~0.5 % of the band variance, far tighter than the factors
    # 2, 2 pi, 4 or 8 pi that separate the conventions
    mean_all = np.mean([np.mean(z * z) for z in zs])
    assert abs(mean_all - band) < N_SIGMA * math.sqrt(total_var) / len(zs)
    assert abs(mean_all / band - 1.0) < 0.03


def test_ore_construction_variance_equals_the_band_integral():
    spec = get_spectrum("ore-low")
    band = spec.variance(2 * math.pi / 120, 2 * math.pi)
    for seed in range(4):
        prof = RandomIrregularity(spec, seed)
        i1, i2 = _bin_integrals(spec, prof.bin_edges)
        var_jitter = np.sum(np.diff(prof.bin_edges) * i2 - i1 * i1)
        assert abs(prof.variance - band) < N_SIGMA * math.sqrt(var_jitter)
        # unbiased bin by bin: E[S(W) dW] = int_bin S, so a rounding-level check of the sum of
        # the bin integrals (1e-12) pins the closed form against the construction's bins
        assert np.sum(i1) == pytest.approx(band, rel=1e-12)


# --- (b) Welch PSD per octave -------------------------------------------------------------------
def test_welch_spectrum_matches_in_every_octave(realisations):
    _, profiles, zs = realisations
    spec = get_spectrum("fra-4")
    w_lo, w_hi = profiles[0].bin_edges[0], profiles[0].bin_edges[-1]
    edges = [w_lo * 2**k for k in range(7)] + [w_hi]  # 6 octaves and the last 0.9 octave
    ratios = []
    for z in zs:
        f, p = signal.welch(z, fs=1.0 / DX, nperseg=int(SEGMENT / DX), detrend="linear")
        omega, s_omega = 2 * math.pi * f, p / (2 * math.pi)  # per cycle/m -> per rad/m
        d_omega = omega[1] - omega[0]
        row = []
        for k in range(len(edges) - 1):
            # power that leaks below the lowest / above the highest edge belongs to the
            # outermost bands (the profile has none outside the band, test below)
            lo = 0.0 if k == 0 else edges[k]
            hi = math.inf if k == len(edges) - 2 else edges[k + 1]
            sel = (omega >= lo) & (omega < hi)
            row.append(np.sum(s_omega[sel]) * d_omega / spec.variance(edges[k], edges[k + 1]))
        ratios.append(row)
    r = np.array(ratios)
    mean, sem = r.mean(axis=0), r.std(axis=0, ddof=1) / math.sqrt(len(zs))
    # Tolerance per octave: N_SIGMA standard errors of the seed average (5 % scatter per seed in
    # the lowest octave, < 1 % above) plus 1 % for the Hann window's leakage across interior
    # octave edges (main lobe +-2 of the 40-1300 lines per octave, leaking both ways).
    assert np.all(np.abs(mean - 1.0) < N_SIGMA * sem + 0.01), (mean, sem)


# --- (c) nothing outside [lambda_min, lambda_max] ------------------------------------------------
def test_construction_stays_inside_the_band():
    for lam_min, lam_max in ((1.0, 120.0), (0.3, 25.0), (2.0, 3.0)):
        prof = RandomIrregularity("ore-high", 3, lambda_min=lam_min, lambda_max=lam_max)
        e, w = prof.bin_edges, prof.wavenumbers
        assert e[0] == pytest.approx(2 * math.pi / lam_max, rel=1e-15)
        assert e[-1] == pytest.approx(2 * math.pi / lam_min, rel=1e-15)
        assert np.all(np.diff(e) > 0)
        assert np.all((w >= e[:-1]) & (w <= e[1:]))  # one line per bin
        # amplitudes follow a_j = sqrt(2 S(W_j) dW_j) (1e-14: a few roundings)
        np.testing.assert_allclose(prof.amplitudes, np.sqrt(2 * prof.spectrum.density(w) * np.diff(e)), rtol=1e-14)
    default = RandomIrregularity("fra-4", 0)
    per_oct = (len(default.wavenumbers)) / math.log2(120.0)
    assert abs(per_oct - DEFAULT_PER_OCTAVE) < 1.0


def test_periodogram_has_no_power_outside_the_band(realisations):
    _, profiles, zs = realisations
    w_lo, w_hi = profiles[0].bin_edges[0], profiles[0].bin_edges[-1]
    f, p = signal.welch(zs[0], fs=1.0 / DX, nperseg=int(SEGMENT / DX), detrend="linear")
    omega = 2 * math.pi * f
    total = np.sum(p)
    # above: Hann sidelobes 1200+ lines away from the top line are < 1e-15 of it (measured 6e-22)
    assert np.sum(p[omega > 1.25 * w_hi]) < 1e-12 * total
    # below: only what detrending each segment leaves in the first lines, ~(lambda_max/(pi
    # L_seg))^2 = 6e-5 of the longest waves' power (measured 2e-5)
    assert np.sum(p[omega < 0.5 * w_lo]) < 1e-4 * total


# --- (d) reproducibility and independence --------------------------------------------------------
_SCRIPT = """
import hashlib, numpy as np
from track_model.random_irregularity import RandomIrregularity
p = RandomIrregularity("fra-4", 7)
x = np.linspace(-50.0, 5000.0, 40001)
print(hashlib.sha256(p.values(x).astype("<f8").tobytes()).hexdigest(), p(1234.5678).hex())
"""

#: Reference for the script above, computed by this module when it was written (x86-64 AMD EPYC,
#: Linux, numpy 2.4.6).  The construction uses only integer RNG output and correctly rounded
#: elementwise arithmetic, so every IEEE-754 machine must reproduce it bit for bit.
_GOLDEN = ("296635c008a5ee502a3d6b4c2f4889281d8288af70ce1405624ffa8597cb24f7", "-0x1.520d29ea06de7p-7")


def _digest(p: RandomIrregularity) -> tuple[str, str]:
    x = np.linspace(-50.0, 5000.0, 40001)
    return hashlib.sha256(p.values(x).astype("<f8").tobytes()).hexdigest(), p(1234.5678).hex()


def test_same_seed_gives_identical_arrays():
    x = np.linspace(0.0, 3000.0, 7001)
    a, b = RandomIrregularity("fra-4", 11), RandomIrregularity("fra-4", 11)
    assert np.array_equal(a.values(x), b.values(x))
    assert a == b and hash(a) == hash(b)
    # the scalar call is the same arithmetic as values(): equal bits, element by element
    za = a.values(x[::97])
    assert all(a(xi) == zi for xi, zi in zip(x[::97], za))
    assert not np.array_equal(a.values(x), RandomIrregularity("fra-4", 12).values(x))


def test_same_seed_same_bits_in_a_fresh_process():
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True, cwd=REPO, env=env, timeout=60
    ).stdout.split()
    here = _digest(RandomIrregularity("fra-4", 7))
    assert tuple(out) == here
    assert here == _GOLDEN  # and the same bits as on the machine that wrote this test


def test_different_seeds_are_uncorrelated(realisations):
    x, profiles, zs = realisations
    n = x.size
    for i, j in ((0, 1), (2, 3), (4, 5)):
        a2, b2 = profiles[i].amplitudes ** 2, profiles[j].amplitudes ** 2
        wa, wb = profiles[i].wavenumbers, profiles[j].wavenumbers
        var_c = np.sum(
            np.outer(a2, b2) / 8 * (_d2(wa[:, None] - wb[None, :], n, DX) + _d2(wa[:, None] + wb[None, :], n, DX))
        )
        m1, m2 = np.mean(zs[i] ** 2), np.mean(zs[j] ** 2)
        r = np.mean(zs[i] * zs[j]) / math.sqrt(m1 * m2)
        sigma_r = math.sqrt(var_c / (m1 * m2))  # ~0.03 for 24 km: the long waves dominate
        assert abs(r) < 3.0 * sigma_r, (r, sigma_r)


def test_cosine_kernel_is_accurate():
    t = np.random.default_rng(0).uniform(-1e5, 1e5, 200_000)
    t = np.concatenate([t, [0.0, 0.25, 0.5, -0.5, 0.125, 1e5 + 0.375]])
    ref = np.cos(2 * math.pi * (t - np.rint(t)))  # reduced first: libm on [-pi, pi]
    # 1e-15 absolute: a few ulps of 1 (the Taylor truncation is < 1e-20)
    assert np.max(np.abs(_cos_turns(t.copy()) - ref)) < 1e-15


# --- the gridded variant ------------------------------------------------------------------------
def test_gridded_profile_is_accurate_and_bitwise_consistent():
    prof = RandomIrregularity("fra-4", 5)
    grid = prof.on_grid(0.0, 2000.0)
    assert isinstance(grid, GriddedIrregularity)
    x = np.random.default_rng(1).uniform(-20.0, 2020.0, 5000)
    zg, zd = grid.values(x), prof.values(x)
    # within the Hermite error bound sum a_j (W_j h)^4/384: 4.5e-8 m, 3e-6 of sigma (15 mm)
    assert np.max(np.abs(zg - zd)) <= grid.error_bound
    assert grid.error_bound < 1e-5 * math.sqrt(prof.variance)
    outside = (x < 0.0) | (x > 2000.0)
    assert np.array_equal(zg[outside], zd[outside])  # the direct sum outside the table
    assert all(grid(xi) == zi for xi, zi in zip(x[:500], zg[:500]))
    assert grid(2000.0) == grid.values(np.array([2000.0]))[0]


def test_slopes_are_the_derivative():
    prof = RandomIrregularity("fra-4", 2)
    x, h = np.linspace(10.0, 60.0, 101), 1e-3
    fd1 = (prof.values(x + h) - prof.values(x - h)) / (2 * h)
    fd2 = (prof.values(x + 2 * h) - prof.values(x - 2 * h)) / (4 * h)
    fd = (4 * fd1 - fd2) / 3  # Richardson: error O((Omega h)^4) ~ 1e-11 relative (measured 8e-12)
    # 1e-10 of the largest slope: the truncation above plus rounding eps z / h ~ 1e-15
    np.testing.assert_allclose(prof.slopes(x), fd, rtol=0.0, atol=1e-10 * np.max(np.abs(fd)))


# --- (e) the resolution check --------------------------------------------------------------------
def test_resolution_check_refuses_coarse_steps_and_accepts_fine_ones():
    prof = RandomIrregularity("fra-4", 0)  # lambda_min = 1 m
    assert check_resolution(prof, 100.0, 8e-5) == pytest.approx(125.0)  # the project's default step
    assert check_resolution(prof, 100.0, 1e-3) == pytest.approx(10.0)  # exactly at the limit
    assert check_resolution(prof, 0.0, 1.0) == math.inf
    assert check_resolution(prof.on_grid(0.0, 10.0), 100.0, 8e-5) == pytest.approx(125.0)
    with pytest.raises(ValueError) as err:
        check_resolution(prof, 100.0, 2e-3)  # 0.2 m per step: 5 steps per shortest wavelength
    msg = str(err.value)
    assert "\n" not in msg and all(k in msg for k in ("`lambda_min`", "`step`", "`v`"))
    with pytest.raises(ValueError, match="`step`"):
        check_resolution(prof, 100.0, 0.0)
    with pytest.raises(ValueError, match="`v`"):
        check_resolution(prof, -1.0, 1e-4)


# --- (f) validation -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"spectrum": "fra-9"}, "`spectrum`"),
        ({"spectrum": 3.0}, "`spectrum`"),
        ({"seed": -1}, "`seed`"),
        ({"seed": 1.5}, "`seed`"),
        ({"seed": True}, "`seed`"),
        ({"lambda_min": 0.0}, "`lambda_min`"),
        ({"lambda_min": math.nan}, "`lambda_min`"),
        ({"lambda_max": 0.5}, "`lambda_max`"),
        ({"per_octave": 0}, "`per_octave`"),
        ({"per_octave": 8.0}, "`per_octave`"),
    ],
)
def test_bad_parameters_give_one_line_errors(kwargs, field):
    args = {"spectrum": "fra-4", "seed": 0, **kwargs}
    with pytest.raises(ValueError) as err:
        RandomIrregularity(**args)
    msg = str(err.value)
    assert field in msg and "\n" not in msg


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda p: p(math.inf), "`x`"),
        (lambda p: p.values([0.0, math.nan]), "`x`"),
        (lambda p: p.on_grid(10.0, 5.0), "`x_end`"),
        (lambda p: p.on_grid(0.0, 10.0, step=0.5), "`step`"),
        (lambda p: p.on_grid(0.0, 1e9), "`step`"),
    ],
)
def test_bad_positions_and_grids_give_one_line_errors(call, field):
    with pytest.raises(ValueError) as err:
        call(RandomIrregularity("fra-4", 0))
    msg = str(err.value)
    assert field in msg and "\n" not in msg
