"""The O(1)-per-step realisation of the track's Green's function (track_model.realisation).

References are independent of the fit: alpha_residues (closed form), green_function_modal
(time-domain modes), step_response_ewm (FFT of the closed form), closed-form responses of
the fitted modes to analytic inputs, and the finite-beam Fig. 5 solution of
tests/reference/finite_beam.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from wheelrail.cosim.component import InputMode
from track_model.track import TrackSetup, TrackState
from wheelrail.cosim.direct import track_component as make_track_component
from track_model.green import alpha_array, green_function_modal, step_response_ewm
from track_model.params import TrackParams
from track_model.realisation import (
    DEFAULT_TOL,
    DynamicResponse,
    attach_mass,
    dynamic_response,
    fit_receptance,
    measure_accuracy,
)
from track_model.receptance import alpha0, alpha_residues

from wheelrail.report.finite_beam import FIG5_REFERENCE_VALUES

TABLE1 = TrackParams()
FIG5 = TrackParams(G_P=0.0)
M1, K1_SPRING, G = 1125.0, 6.3e6, 9.81  # Table 1 wheel mass and lower spring; gravity
CASES = [
    pytest.param(TABLE1, 100.0, id="table1-100"),
    pytest.param(FIG5, 100.0, id="GP0-100"),
    pytest.param(TABLE1, 0.0, id="table1-0"),
    pytest.param(TABLE1, 0.9 * TABLE1.v_cr, id="table1-0.9vcr"),
]


def _run(resp: DynamicResponse, P, h: float, n: int, r=None) -> np.ndarray:
    """w0 at t = 0, h, ..., n h for P(t) (callable), from resp.initial(P(0))."""
    r = resp.initial(P(0.0)) if r is None else r
    w = [resp.deflection(r, P(0.0))]
    for i in range(n):
        r = resp.advance(r, P(i * h), P((i + 1) * h), h)
        w.append(resp.deflection(r, P((i + 1) * h)))
    return np.array(w)


@pytest.mark.parametrize("params, v", CASES)
def test_fit_is_stable_strictly_proper_and_statically_exact(params, v):
    fit = fit_receptance(params, v)
    assert np.all(fit.poles.real < 0)
    # h(0) = 0 and alpha(0; v) are imposed on the fit, to the accuracy of its least-squares solve
    # (13-16 poles): measured <= 1.7e-13 of max|r| and 3.8e-15 relative on three BLAS kernels
    # (Haswell, Sandybridge, Nehalem); abs=0, since alpha ~ 5e-8 m/N is below pytest's default abs
    assert abs(np.dot(fit.mult, fit.residues.real)) <= 1e-12 * np.abs(fit.residues).max()  # h(0)=0
    assert fit.receptance(0.0).real == pytest.approx(alpha0(params, v), rel=1e-10, abs=0)
    assert fit.alpha_error <= DEFAULT_TOL


@pytest.mark.parametrize("params, v", CASES)
def test_fit_matches_closed_form_across_the_band(params, v):
    fit = fit_receptance(params, v)
    rng = np.random.default_rng(7)
    Om = np.concatenate((rng.uniform(0, 4 * params.cutoff_frequency, 20),
                         np.exp(rng.uniform(0, math.log(fit.omega_max), 20)), [3 * fit.omega_max]))
    exact = np.array([alpha_residues(params, v, w) for w in Om])
    assert np.abs(fit.receptance(Om) - exact).max() <= 2 * DEFAULT_TOL * fit.alpha0


@pytest.mark.parametrize("params, v", CASES[:2])
def test_realised_h_matches_modal(params, v):
    fit = fit_receptance(params, v)
    t = np.concatenate((np.geomspace(1e-4, 1e-2, 10), np.linspace(0.012, 0.6, 20)))
    h = green_function_modal(params, v, t)
    assert np.abs(fit.impulse_response(t) - h).max() <= 3e-4 * np.abs(h).max()


@pytest.mark.parametrize("params, v", CASES[:2])
def test_stepped_step_response_matches_integral_of_h(params, v):
    """Load 1 N applied suddenly at t = 0 on the track at rest: w0(t) = int_0^t h."""
    resp = dynamic_response(params, v)
    w = _run(resp, lambda t: 1.0, 1e-4, 6000)
    t, s = step_response_ewm(params, v, 0.6, 6001)
    assert np.abs(w - s).max() <= 1e-5 * alpha0(params, v)
    # the stepped map and the closed form of the same fit: round-off (measured 7.6e-15 alpha0)
    np.testing.assert_allclose(w, resp.fit.step_response(t), rtol=0, atol=1e-12 * alpha0(params, v))


def test_state_size_is_constant_and_copied():
    resp = dynamic_response(TABLE1, 100.0)
    r0 = resp.initial(1.0)
    r = r0
    for i in range(2000):
        r = resp.advance(r, 1.0, 1.0 + 1e-3 * i, 1e-4)
    assert isinstance(r, np.ndarray) and r.dtype == np.float64
    assert r.shape == r0.shape == (resp.n_states,)
    s = TrackState(0.2, 1.0, r)
    c = s.copy()
    c.r[:] = 0.0
    assert np.any(s.r != 0.0)  # TrackState.copy gave an independent array


def test_first_order_hold_is_exact_for_linear_load_with_any_steps():
    """P = a + b t: closed-form modal response; uniform and irregular steps agree to round-off."""
    resp = dynamic_response(TABLE1, 100.0)
    fit = resp.fit
    a, b = 5e4, 2e5
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.3e-4, 3e-4, 600)
    t_end = steps.sum()
    r, t = resp.initial(a), 0.0
    for h in steps:
        r = resp.advance(r, a + b * t, a + b * (t + h), h)
        t += h
    p = fit.poles
    x = a * np.expm1(p * t_end) / p + b * (np.expm1(p * t_end) - p * t_end) / p**2
    exact = float(np.dot(fit.mult, (fit.residues * x).real))
    # the hold is exact for a linear load: round-off of 600 steps (measured 5e-16 relative); abs=0,
    # the deflection (~3e-3 m) times 1e-10 is below pytest's default abs
    assert resp.deflection(r, a + b * t_end) == pytest.approx(exact, rel=1e-10, abs=0)


def test_step_refinement_converges_at_second_order():
    """Smooth P = sin(w t) (50 Hz): the only error is the piecewise-linear hold, O(h^2)."""
    resp = dynamic_response(FIG5, 100.0)
    fit, w, t_end = resp.fit, 2 * math.pi * 50.0, 0.1
    p = fit.poles
    x = ((np.exp(1j * w * t_end) - np.exp(p * t_end)) / (1j * w - p)
         - (np.exp(-1j * w * t_end) - np.exp(p * t_end)) / (-1j * w - p)) / 2j
    exact = float(np.dot(fit.mult, (fit.residues * x).real))
    errors = []
    for n in (100, 200, 400, 800):
        errors.append(abs(_run(resp, lambda t: math.sin(w * t), t_end / n, n)[-1] - exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(np.abs(ratios - 4.0) < 0.2), ratios
    assert errors[-1] <= 0.25 * (w * t_end / 800) ** 2 * fit.alpha0  # ~ (w h)^2 / 8 measured


def test_static_limit():
    for params, v in ((TABLE1, 100.0), (FIG5, 100.0)):
        a0, P = alpha0(params, v), 98.1e3
        pre = dynamic_response(params, v, preload=True)
        r = pre.initial(P)
        assert pre.deflection(r, P) == pytest.approx(a0 * P, rel=1e-10, abs=0)  # measured 4e-15
        w = _run(pre, lambda t: P, 1e-3, 500, r)
        assert np.abs(w - a0 * P).max() <= 1e-10 * a0 * P  # steady state stays put
        rest = dynamic_response(params, v)
        assert rest.deflection(rest.initial(P), P) == 0.0
        assert _run(rest, lambda t: P, 1e-3, 2500)[-1] == pytest.approx(a0 * P, rel=1e-6)


def _fig5_run(resp: DynamicResponse, h: float, t_end: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 4–5 oscillator (mass m1 on spring k1, massless lower end on the rail) from rest,
    gravity applied at t = 0: trapezoidal rule for the mass, the track's step solved exactly
    for P_end (w0_end = c + d P_end with the FOH coefficients)."""
    fit = resp.fit
    E, G0, G1 = resp.step_coefficients(h)
    d = float(np.dot(fit.mult, (fit.residues * G1).real))
    r, P, u, vel, acc = resp.initial(0.0), 0.0, 0.0, 0.0, G
    w0, w1 = [0.0], [0.0]
    for _ in range(int(round(t_end / h))):
        c = float(np.dot(fit.mult, (fit.residues * (E * r.view(complex) + G0 * P)).real))
        U = u + h * vel + h * h / 4 * acc
        P_end = K1_SPRING * (U + h * h * G / 4 - c) / (1 + K1_SPRING * (h * h / (4 * M1) + d))
        acc_end = G - P_end / M1
        u, vel, acc = U + h * h / 4 * acc_end, vel + h / 2 * (acc + acc_end), acc_end
        r, P = resp.advance(r, P, P_end, h), P_end
        w0.append(resp.deflection(r, P))
        w1.append(u)
    return np.array(w0), np.array(w1)


def test_fig5_moving_oscillator_matches_finite_beam_reference():
    """Paper Fig. 5 (G_P = 0, v = 100 m/s): normalised w0, w1 within 5e-5 of the independent
    finite-beam modal solution (converged to ~2e-5); Richardson removes the O(h^2) of the
    mass's trapezoidal rule."""
    resp = dynamic_response(FIG5, 100.0)
    w_static = M1 * G * alpha0(FIG5, 100.0)
    a0_, a1_ = _fig5_run(resp, 1e-4)
    b0_, b1_ = _fig5_run(resp, 5e-5)
    w0 = (4 * b0_[::2] - a0_) / 3 / w_static
    w1 = (4 * b1_[::2] - a1_) / 3 / w_static
    for t, (ref0, ref1) in FIG5_REFERENCE_VALUES.items():
        i = int(round(t / 1e-4))
        assert abs(w0[i] - ref0) < 5e-5 and abs(w1[i] - ref1) < 5e-5, t


def test_rigid_wheel_via_attached_mass_matches_frequency_domain():
    """Wheel m1 rigidly on the rail (Eq. 7) under m1 g from rest: attach_mass vs the FFT of
    alpha/(1 - m1 Omega^2 alpha) (exponential window, images of the constant end value
    removed); the discretisation is exact for a constant load, so h = 1e-3 s is enough."""
    params, v = FIG5, 100.0
    a0 = alpha0(params, v)
    resp = DynamicResponse(attach_mass(fit_receptance(params, v), M1))
    w = _run(resp, lambda t: M1 * G, 1e-3, 600) / (M1 * G * a0)
    n, t_max, eta = 6001, 0.6, 8.0 / 0.6
    dt = t_max / (n - 1)
    period = 2 * (n - 1) * dt
    Om = 2 * np.pi * np.fft.fftfreq(2 * (n - 1), d=dt) - 1j * eta
    alpha = alpha_array(params, v, Om)
    s = np.fft.ifft(alpha / (1 - M1 * Om**2 * alpha) / (1j * Om)).real * (2 * (n - 1) / period)
    s = s[:n] * np.exp(eta * np.arange(n) * dt)
    s -= a0 * sum(math.exp(-eta * m * period) for m in range(1, 4))  # images s(t + m period) ~ a0
    assert np.abs(w - s[::10] / a0).max() < 1e-4
    r = resp.initial(M1 * G)
    for _ in range(12000):  # coupled mode decays at 1.67 1/s
        r = resp.advance(r, M1 * G, M1 * G, 1e-3)
    P_contact = M1 * G - M1 * resp.acceleration(r, M1 * G)
    assert P_contact == pytest.approx(M1 * G, rel=1e-6)  # the wheel at rest carries its weight


def test_naive_rigid_inversion_diverges():
    """Solving w1 = w0 for P_end step by step against the FOH track is unstable (discrete zero
    near -1.5): the reason for attach_mass."""
    resp = dynamic_response(FIG5, 100.0)
    fit, h = resp.fit, 1e-4
    E, G0, G1 = resp.step_coefficients(h)
    d = float(np.dot(fit.mult, (fit.residues * G1).real))
    r, P, u, vel, acc, Ps = resp.initial(0.0), 0.0, 0.0, 0.0, G, []
    for _ in range(60):
        c = float(np.dot(fit.mult, (fit.residues * (E * r.view(complex) + G0 * P)).real))
        U = u + h * vel + h * h / 4 * acc
        P_end = (U + h * h * G / 4 - c) / (d + h * h / (4 * M1))
        acc_end = G - P_end / M1
        u, vel, acc = U + h * h / 4 * acc_end, vel + h / 2 * (acc + acc_end), acc_end
        r, P = resp.advance(r, P, P_end, h), P_end
        Ps.append(P)
    assert abs(Ps[-1]) > 1e6 * M1 * G


def test_track_component_with_dynamic_response():
    setup = TrackSetup(FIG5, 100.0, response=dynamic_response(FIG5, 100.0))
    comp = make_track_component(setup, InputMode.STEP_END)
    comp.set_input(1e4)
    comp.start()
    w = []
    for i in range(100):
        comp.set_input(1e4)
        comp.do_step(i * 1e-4, 1e-4)
        w.append(comp.outputs()["w0"])
    direct = _run(setup.response, lambda t: 1e4, 1e-4, 100)
    np.testing.assert_allclose(w, direct[1:], rtol=1e-12)  # the same arithmetic (measured: exact)


def test_factory_caches_fit_and_validates():
    a = dynamic_response(TABLE1, 100.0)
    b = dynamic_response(TABLE1, 100.0, preload=True)
    assert a.fit is b.fit and not a.preload and b.preload
    with pytest.raises(ValueError, match="`c`"):
        dynamic_response(TrackParams(c=0.0), 100.0)
    with pytest.raises(ValueError, match="`tol`"):
        dynamic_response(TABLE1, 100.0, tol=0.5)
    with pytest.raises(ValueError, match="`v`"):
        dynamic_response(TABLE1, 700.0)
    with pytest.raises(ValueError, match="`h`"):
        a.advance(a.initial(0.0), 0.0, 0.0, 0.0)


def test_measured_accuracy_table1():
    acc = measure_accuracy(TABLE1, 100.0)
    assert acc.t_window >= 0.6
    assert acc.alpha_error <= DEFAULT_TOL
    assert acc.static_error <= 1e-6
    assert acc.h_error <= 1e-3
    assert acc.step_error <= 1e-5
