"""The discrete track's frequency domain against the transfer-matrix method (tests/reference/periodic_tmm.py):
the pinned–pinned root, the static compliance k^-1(s), the receptance alpha(f; s) and its features."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import argrelextrema

from tests.reference.periodic_tmm import PeriodicBeam, pinned_pinned, point_receptance
from track_model.discrete.frequency import pinned_pinned_frequency, static_compliance
from track_model.discrete.modal import ring_modes
from track_model.discrete.params import DiscreteTrackParams

threadpoolctl = pytest.importorskip("threadpoolctl")

UIC60 = DiscreteTrackParams()
UIC60_EB = DiscreteTrackParams(rail="euler-bernoulli")


def _beam(p: DiscreteTrackParams) -> PeriodicBeam:
    return PeriodicBeam(p.d, p.EI, p.shear_flexibility, p.rhoA, p.rotary_inertia, p.beta_r, p.support_impedance)


def _tmm(p: DiscreteTrackParams, f: np.ndarray, s: float) -> np.ndarray:
    return point_receptance(_beam(p), 2.0 * math.pi * f, s)


@pytest.fixture(scope="module", params=[UIC60, UIC60_EB], ids=["timoshenko", "euler-bernoulli"])
def case(request):
    """Both rails: the model's and the reference's |alpha| at s = 0 and d/2 on a log grid
    10-3000 Hz with a fine band round pinned–pinned (features to 0.1 %)."""
    p = request.param
    f_pp = pinned_pinned_frequency(p)
    f = np.unique(np.r_[np.geomspace(10.0, 3000.0, 300), np.linspace(0.97 * f_pp, 1.06 * f_pp, 300)])
    f = f[f <= 3000.0]
    with threadpoolctl.threadpool_limits(1):  # small dense eigenproblems: threads only contend
        model = ring_modes(p).receptance(f, [0.0, p.d / 2])  # the defaults: 200 bays, 48 elements, 60 kHz
    ref = np.stack([_tmm(p, f, 0.0), _tmm(p, f, p.d / 2)], axis=1)
    return p, f, np.abs(model), np.abs(ref)


@pytest.mark.parametrize("p", [UIC60, UIC60_EB], ids=["timoshenko", "euler-bernoulli"])
def test_pinned_pinned_closed_form_is_the_span_root(p):
    f_pp = pinned_pinned_frequency(p)
    assert pinned_pinned(_beam(p), 0.8 * f_pp, 1.2 * f_pp) == pytest.approx(f_pp, rel=1e-9)


def test_pinned_pinned_timoshenko_against_euler_bernoulli():
    # the notes: about 1.07 kHz against 1.42 kHz for UIC60 at d = 0.6 m
    assert pinned_pinned_frequency(UIC60) == pytest.approx(1068.74, abs=0.01)
    assert pinned_pinned_frequency(UIC60_EB) == pytest.approx(1422.44, abs=0.01)


@pytest.mark.parametrize("p", [UIC60, UIC60_EB], ids=["timoshenko", "euler-bernoulli"])
def test_static_compliance_at_every_s(p):
    s = np.r_[np.linspace(0.0, p.d, 25), -0.1234, 0.6 * 7 + 0.0517]  # off the grid, other bays
    ref = np.array([point_receptance(_beam(p), 0.0, si % p.d)[0].real for si in s])
    with threadpoolctl.threadpool_limits(1):
        k_inv = static_compliance(p, s)
    assert np.max(np.abs(k_inv / ref - 1.0)) < 1e-4
    variation = k_inv.max() / k_inv.min() - 1.0  # the stiffness varies within a bay by ~3 % (Timoshenko)
    assert (0.02 < variation < 0.04) if p.timoshenko else (variation < 0.01)


def _peak(f: np.ndarray, a: np.ndarray, lo: float, hi: float, minimum: bool = False) -> tuple[float, float]:
    """Frequency and value of the extreme of a in [lo, hi], refined by a parabola in log|a|."""
    band = np.flatnonzero((f >= lo) & (f <= hi))
    y = np.log(a[band])
    i = int(np.argmin(y) if minimum else np.argmax(y))
    i = min(max(i, 1), band.size - 2)
    x0, x1, x2 = f[band[i - 1:i + 2]]
    y0, y1, y2 = y[i - 1:i + 2]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    A = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    B = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
    xv = -B / (2 * A)
    return xv, math.exp(y1 + A * (xv * xv - x1 * x1) + B * (xv - x1))  # the parabola A x^2 + B x + c at xv


def test_receptance_features(case):
    p, f, model, ref = case
    f_pp = pinned_pinned_frequency(p)
    checks = (  # (what, column, band, minimum, frequency tolerance, magnitude tolerance)
        ("track resonance", 0, (20.0, 250.0), False, 0.02, 0.01),
        ("rail-on-pad resonance", 0, (250.0, 0.9 * f_pp), False, 0.02, 0.01),
        ("pinned-pinned peak at mid-span", 1, (0.97 * f_pp, 1.03 * f_pp), False, 1e-3, 0.05),
        ("anti-resonance over a sleeper", 0, (1.0 * f_pp, 1.06 * f_pp), True, 1e-3, 0.05),
    )
    for what, col, (lo, hi), minimum, tol_f, tol_a in checks:
        fm, am = _peak(f, model[:, col], lo, hi, minimum)
        fr, ar = _peak(f, ref[:, col], lo, hi, minimum)
        assert abs(fm / fr - 1.0) < tol_f and abs(am / ar - 1.0) < tol_a, (what, fm, fr, am, ar)


def test_receptance_whole_curve(case):
    p, f, model, ref = case
    f_pp = pinned_pinned_frequency(p)
    err = np.abs(model / ref - 1.0)
    anti = np.concatenate([f[argrelextrema(ref[:, c], np.less)[0]] for c in range(2)])
    near_anti = np.any(np.abs(f[:, None] / anti[None, :] - 1.0) <= 0.03, axis=1)
    near_pp = np.abs(f - f_pp) <= 20.0
    for col in range(2):
        worst = f[np.argmax(np.where(near_anti | near_pp, 0.0, err[:, col]))]
        assert np.max(err[~near_anti & ~near_pp, col]) < 0.01, (col, worst)
        assert np.max(err[~near_anti & near_pp, col]) < 0.05
