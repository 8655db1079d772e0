"""The moving-point receptance alpha(Omega; v) off Omega = 0: closed form vs quadrature, and
what the load speed does above the cut-off frequency sqrt(K0/rho).

Physics checked (time convention e^{i Omega t}, moving coordinate s = x - v t, waves
e^{i(Omega t + k s)}, whose fixed-frame frequency is omega = Omega - k v):

* alpha is the transform of a real h(t), so alpha(-Omega) = conj(alpha(Omega)) at any v:
  there is no +-Omega asymmetry of |alpha| to look for;
* the Doppler effect is in the wavenumbers: above the (moving-frame) radiation threshold
  Omega_c(v) = min_k (omega(k) - k v) two roots of D are nearly real — one radiated ahead of the
  load (upper half plane, decays for s -> +inf), one behind; at v = 0 they are +-k0, for
  v > 0 the wave ahead is shorter and higher in frequency, to first order
  |k_ahead| - |k_behind| = 2 k0 v / c_g(k0);
* the speed effect on alpha is concentrated at and just above cut-off, small well below
  it (quasi-static O(v^2) softening) and vanishing far above it like
  (3 rho v^2 / 8)/(sqrt(EI rho) Omega) (the free-beam limit, independent of v).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from track_model.green import alpha_array
from track_model.params import TrackParams
from track_model.receptance import alpha_quadrature, alpha_residues, dispersion_roots

TABLE1 = TrackParams()
FIG5 = TrackParams(G_P=0.0)
RATIOS = (0.0, 0.3, 0.7, 0.95, 1.0, 1.05, 1.5, 2.0, 4.0, 8.0)  # Omega / sqrt(K0/rho)


@pytest.mark.parametrize("params", [TABLE1, FIG5], ids=["table1", "GP0"])
@pytest.mark.parametrize("speed", ["0", "100", "0.5vcr", "0.9vcr"])
def test_residues_match_quadrature(params, speed):
    v = {"0": 0.0, "100": 100.0, "0.5vcr": 0.5 * params.v_cr, "0.9vcr": 0.9 * params.v_cr}[speed]
    wc = params.cutoff_frequency
    for r in RATIOS:
        Om = r * wc
        exact = alpha_residues(params, v, Om)
        quad = alpha_quadrature(params, v, Om, eta=0.0, epsrel=1e-10)
        assert abs(quad - exact) <= 1e-8 * abs(exact), (r, v)


@pytest.mark.parametrize("v", [100.0, 400.0])
def test_conjugate_symmetry(v):
    for Om in (0.5, 1.0, 2.0, 5.0):
        Om *= TABLE1.cutoff_frequency
        a_plus, a_minus = alpha_residues(TABLE1, v, Om), alpha_residues(TABLE1, v, -Om)
        assert a_minus == pytest.approx(np.conj(a_plus), rel=1e-12)


def _propagating(params, v, Om):
    """(k_ahead, k_behind): the two roots nearest the real axis, split by half plane."""
    k = dispersion_roots(params, v, Om)
    k = k[np.argsort(np.abs(k.imag))][:2]
    ahead, behind = k[k.imag > 0], k[k.imag < 0]
    assert ahead.size == 1 and behind.size == 1
    assert np.all(np.abs(k.imag) < 0.1 * np.abs(k.real))  # lightly damped waves
    return ahead[0], behind[0]


def _group_velocity(params, k):
    om = math.sqrt((params.EI * k**4 + params.K1 * k**2 + params.K0) / params.rho)
    return (4 * params.EI * k**3 + 2 * params.K1 * k) / (2 * params.rho * om)


@pytest.mark.parametrize("params", [TABLE1, FIG5], ids=["table1", "GP0"])
def test_doppler_split_of_radiated_wavenumbers(params):
    Om = 2.0 * params.cutoff_frequency
    ka, kb = _propagating(params, 0.0, Om)
    assert abs(ka.real) == pytest.approx(abs(kb.real), rel=1e-10)  # symmetric at rest
    k0 = abs(ka.real)
    prev = 0.0
    for v in (10.0, 50.0, 100.0, 200.0):
        ka, kb = _propagating(params, v, Om)
        split = abs(ka.real) - abs(kb.real)
        assert split > prev  # the wave ahead is shorter, increasingly so with speed
        prev = split
        assert Om - ka.real * v > Om > Om - kb.real * v  # frequency raised ahead, lowered behind
    ka, kb = _propagating(params, 10.0, Om)
    first_order = 2.0 * k0 * 10.0 / _group_velocity(params, k0)
    assert abs(ka.real) - abs(kb.real) == pytest.approx(first_order, rel=0.02)


def _threshold(params, v):
    """Omega_c(v) = min_k (omega(k) - k v): lowest moving-frame frequency that radiates."""
    def f(k):
        return math.sqrt((params.EI * k**4 + params.K1 * k**2 + params.K0) / params.rho) - k * v

    return minimize_scalar(f, bounds=(0.0, 10.0), method="bounded", options={"xatol": 1e-12}).fun


@pytest.mark.parametrize("params", [TABLE1, FIG5], ids=["table1", "GP0"])
def test_radiation_threshold_drops_below_cutoff_with_speed(params):
    undamped = TrackParams(E=params.E, I=params.I, rho=params.rho, K0=params.K0, c=0.0,
                           G_P=params.G_P, H_P=params.H_P)
    beta = (params.K0 / (4 * params.EI)) ** 0.25
    prev = math.inf
    for v in (0.0, 100.0, 300.0, 0.9 * params.v_cr):
        Om_c = _threshold(params, v)
        assert Om_c < prev
        prev = Om_c
        for factor, n_real in ((0.98, 0), (1.02, 2)):
            k = dispersion_roots(undamped, v, factor * Om_c)
            assert np.sum(np.abs(k.imag) < 1e-6 * beta) == n_real, (v, factor)
    assert _threshold(params, 0.0) == pytest.approx(params.cutoff_frequency, rel=1e-9)


@pytest.mark.parametrize("params, v", [(TABLE1, 50.0), (TABLE1, 100.0), (FIG5, 50.0), (FIG5, 100.0)])
def test_speed_effect_concentrated_above_cutoff(params, v):
    wc = params.cutoff_frequency
    below = np.linspace(0.0, 0.5, 51) * wc
    above = np.linspace(1.0, 2.0, 101) * wc

    def departure(Om):
        a0 = alpha_array(params, 0.0, Om)
        return np.abs(alpha_array(params, v, Om) - a0) / np.abs(a0)

    assert departure(above).max() > 5.0 * departure(below).max()
    # far above cut-off the speed effect dies out like the free-beam expansion predicts
    Om = 40.0 * wc
    ratio = alpha_array(params, v, Om) / alpha_array(params, 0.0, Om) - 1.0
    predicted = -(3.0 * params.rho * v * v / 8.0) / math.sqrt(params.EI * params.rho) / (1j * Om)
    assert abs(ratio - predicted) <= 0.1 * abs(predicted)
