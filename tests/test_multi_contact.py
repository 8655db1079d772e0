"""Rail response under several moving contacts: per-offset rational fits and the vector protocol.

References independent of the fits: alpha_offset (residues) at any Omega, the wavenumber-mode
Green's function h(xi, t) (green_function_modal_offset), an exponential-window FFT of
alpha(Omega; v, xi)/(i Omega) for step responses (Kausel & Roësset 1992), the quasi-static
matrix A, and the fixed-frame modal observation of track_model.observation (no moving frame,
no fit) for a full two-wheel run from rest.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from track_model.multi_contact import (
    DEFAULT_COUPLING_TOL,
    dynamic_multi_response,
    fit_offset_receptance,
    quasi_static_multi_response,
)
from track_model.observation import RingGrid, observe
from track_model.offset_receptance import (
    alpha_offset,
    deflection_line,
    green_function_modal_offset,
)
from track_model.params import TrackParams
from track_model.realisation import dynamic_response
from track_model.receptance import alpha0

TABLE1 = TrackParams()
V = 100.0
A0 = alpha0(TABLE1, V)
BOGIE = [0.0, 2.5]


def _ewm_step(params, v, xi, t_max=0.6, n=30001, eta_T=8.0):
    """int_0^t h(xi, .) by FFT of alpha(Omega - i eta; v, xi)/(i (Omega - i eta)).  The step
    response does not decay, so its periodic images need the strong window (e^{-2 eta T} =
    1e-7 of the static value); the Omega^{-5/2} spectrum cut at 1.6e5 rad/s (dt = 2e-5 s)
    leaves ~1e-5 alpha0 (runs with dt halved move it by that much)."""
    dt = t_max / (n - 1)
    eta = eta_T / t_max
    Om = 2 * math.pi * np.fft.fftfreq(2 * (n - 1), d=dt) - 1j * eta
    s = np.fft.ifft(alpha_offset(params, v, xi, Om) / (1j * Om)).real[:n] / dt
    t = np.arange(n) * dt
    return t, s * np.exp(eta * t)


def _run(resp, P, h, n, state=None):
    """u at t = 0, h, ..., n h for P(t) (callable -> array), from resp.initial(P(0))."""
    state = resp.initial(P(0.0)) if state is None else state
    out = [resp.deflections(state, P(0.0))]
    for i in range(n):
        state = resp.advance(state, P(i * h), P((i + 1) * h), h)
        out.append(resp.deflections(state, P((i + 1) * h)))
    return np.array(out)


@pytest.mark.parametrize("v", [V, 0.9 * TABLE1.v_cr], ids=["100", "0.9vcr"])
@pytest.mark.parametrize("xi", [2.5, -2.5])
def test_offset_fit_is_stable_causal_and_statically_exact(xi, v):
    fit, a0 = fit_offset_receptance(TABLE1, v, xi), alpha0(TABLE1, v)
    assert not fit.dropped and np.all(fit.poles.real < 0)
    assert abs(np.dot(fit.mult, fit.residues.real)) <= 1e-12 * np.abs(fit.residues).max()  # h(xi,0)=0
    # exact static value (at 0.9 v_cr the line oscillates: alpha(0; v, 2.5) = -0.065 alpha0)
    # (measured 1.4e-11 relative on three BLAS kernels; abs=0: the line is ~1e-8 m/N)
    assert fit.receptance(0.0).real == pytest.approx(float(deflection_line(TABLE1, v, xi)), rel=1e-9, abs=0)
    assert fit.alpha_error <= DEFAULT_COUPLING_TOL
    # random frequencies across and beyond the band (to 3x its edge): 2 x tol, as for xi = 0
    rng = np.random.default_rng(11)
    Om = np.r_[rng.uniform(0, 1.2e3, 30), np.exp(rng.uniform(0, math.log(3 * fit.omega_max), 60))]
    err = np.abs(fit.receptance(Om) - alpha_offset(TABLE1, v, xi, Om)).max()
    assert err <= 2 * DEFAULT_COUPLING_TOL * a0


@pytest.mark.parametrize("xi", [2.5, -2.5])
def test_offset_fit_time_responses(xi):
    fit = fit_offset_receptance(TABLE1, V, xi)
    # impulse response vs wavenumber modes: 5e-4 of max|h| for t >= 1 ms (measured 3e-4).  Before
    # that, h(xi, t) is the Euler–Bernoulli precursor chirp, whose frequency xi^2/(4 a t^2) passes
    # the band edge (3e5 rad/s) near 0.1 ms: the fit does not follow it (error 1e-2 at 0.1 ms)
    t = np.r_[np.geomspace(1e-3, 1e-2, 6), np.linspace(0.02, 0.6, 12)]
    hm = green_function_modal_offset(TABLE1, V, xi, t)
    assert np.abs(fit.impulse_response(t) - hm).max() <= 5e-4 * np.abs(hm).max()
    # step response (load applied suddenly) vs EWM: 5e-5 alpha0, measured 1.1e-5 / 1.6e-5 (the
    # fit's H-inf error 1e-4, averaged by the integration, and the EWM's own ~1e-5)
    ts, s = _ewm_step(TABLE1, V, xi)
    assert np.abs(fit.step_response(ts) - s).max() <= 5e-5 * A0
    assert fit.step_response(50.0) == pytest.approx(fit.static, rel=1e-9, abs=0)  # decayed; measured 1.4e-11


def test_single_contact_equals_dynamic_response():
    multi, single = dynamic_multi_response(TABLE1, V, [0.0]), dynamic_response(TABLE1, V)
    assert multi.n_states == single.n_states
    def P(t):
        return 1e5 * (1.0 + 0.3 * math.sin(300 * t))

    u = _run(multi, lambda t: np.array([P(t)]), 1e-4, 500)[:, 0]
    r, w = single.initial(P(0.0)), [0.0]
    for i in range(500):
        r = single.advance(r, P(i * 1e-4), P((i + 1) * 1e-4), 1e-4)
        w.append(single.deflection(r, P((i + 1) * 1e-4)))
    np.testing.assert_allclose(u, w, rtol=0, atol=1e-12 * A0 * 1e5)  # same sums, other order: 7e-16 measured


def test_constant_loads_converge_to_superposed_deflection_lines():
    P = np.array([98.1e3, 80e3])
    qs = quasi_static_multi_response(TABLE1, V, BOGIE)
    lines = np.array([deflection_line(TABLE1, V, [0.0, 2.5]), deflection_line(TABLE1, V, [-2.5, 0.0])])
    np.testing.assert_allclose(qs.deflections(None, P), lines @ P, rtol=1e-13)  # a 2 x 2 product: exact
    dyn = dynamic_multi_response(TABLE1, V, BOGIE)
    u = _run(dyn, lambda t: P, 1e-3, 2500)
    # from rest: e^{-13 x 2.5} ~ 1e-14 of transient left; the fits' statics are exact: 1e-8
    np.testing.assert_allclose(u[-1], lines @ P, rtol=1e-8)
    assert u[-1][1] > lines[1, 1] * P[1] + 0.36 * A0 * P[0]  # the leading wheel loads the trailer
    pre = dynamic_multi_response(TABLE1, V, BOGIE, preload=True)
    u = _run(pre, lambda t: P, 1e-3, 300)
    assert np.abs(u - lines @ P).max() <= 1e-10 * A0 * P.max()  # the steady state stays put


def test_two_wheels_far_apart_behave_like_single_wheels():
    far = [0.0, 200.0]
    A = quasi_static_multi_response(TABLE1, V, far).A
    assert abs(A[0, 1]) < 1e-25 * A0 and abs(A[1, 0]) < 1e-25 * A0  # static: e^{-0.64 x 200}
    # dynamically the 200 m coupling is NOT negligible at the threshold tolerance: waves at
    # ~175 Hz cross 200 m on this lightly damped track, sup|alpha| = 1.0e-2 / 1.3e-2 alpha0
    with pytest.raises(ValueError, match="pole pairs needed"):
        dynamic_multi_response(TABLE1, V, far)
    dyn = dynamic_multi_response(TABLE1, V, far, coupling_tol=2e-2)
    bounds = {(i, j): b for i, j, xi, b in dyn.dropped}
    assert set(bounds) == {(0, 1), (1, 0)}
    assert 0.5e-2 < bounds[(0, 1)] < 2e-2 and 0.5e-2 < bounds[(1, 0)] < 2e-2
    single = dynamic_multi_response(TABLE1, V, [0.0])
    def P(t):
        return np.array([1e5, 7e4]) * (1.0 + 0.2 * math.sin(200 * t))

    u = _run(dyn, P, 2e-4, 1500)
    for j in (0, 1):
        uj = _run(single, lambda t, j=j: P(t)[j:j + 1], 2e-4, 1500)[:, 0]
        np.testing.assert_allclose(u[:, j], uj, rtol=0, atol=1e-14 * A0 * 1e5)  # the same arithmetic: exact
    # what was dropped, for a load applied suddenly: max_t |int_0^t h(+-200 m)| = 6.6e-4 / 9.2e-4
    # alpha0 (measured), under the recorded H-inf bounds
    for i, j, xi, bound in dyn.dropped:
        _, s = _ewm_step(TABLE1, V, xi)
        assert np.abs(s).max() <= bound * A0


def test_step_compliance():
    dyn = dynamic_multi_response(TABLE1, V, BOGIE)
    assert np.all(dyn.instantaneous_compliance() == 0.0)
    qs = quasi_static_multi_response(TABLE1, V, BOGIE)
    assert np.all(qs.step_compliance(1e-4) == qs.A)
    C1, C2 = dyn.step_compliance(1e-4), dyn.step_compliance(4e-4)
    # finite difference of the step map in P_end: exact (linear), round-off only
    r0, P0 = dyn.initial(np.zeros(2)), np.zeros(2)
    for j in range(2):
        e = np.eye(2)[j]
        u = dyn.deflections(dyn.advance(r0, P0, e, 1e-4), e)
        np.testing.assert_allclose(u, C1[:, j], rtol=1e-12, atol=1e-30)
    # diagonal ~ h^{3/2} (h(t) ~ B sqrt t): ratio 4^{3/2} = 8 within 5 %; the cross terms only
    # see the precursor (h(2.5 m, 0.1 ms) ~ 1e-8 m/(N s), 1e-3 of h(0, 0.1 ms)): 3e-3 measured
    assert np.diag(C2) / np.diag(C1) == pytest.approx(8.0, rel=0.05)
    assert abs(C1[0, 1]) < 1e-2 * C1[0, 0] and abs(C1[1, 0]) < 1e-2 * C1[0, 0]


def test_validation_and_state():
    dyn = dynamic_multi_response(TABLE1, V, BOGIE)
    for bad in ([1.0], [1.0, math.nan], [[1.0, 2.0]]):
        with pytest.raises(ValueError, match="`P`"):
            dyn.initial(bad)
    with pytest.raises(ValueError, match="`h`"):
        dyn.advance(dyn.initial([1.0, 1.0]), [1.0, 1.0], [1.0, 1.0], 0.0)
    with pytest.raises(ValueError, match="`c`"):
        fit_offset_receptance(TrackParams(c=0.0), V, 2.5)
    with pytest.raises(ValueError, match="`tol`"):
        fit_offset_receptance(TABLE1, V, 2.5, 0.5)
    r = dyn.initial([1.0, 1.0])
    assert r.dtype == np.float64 and r.shape == (dyn.n_states,)
    r2 = dyn.advance(r, [1.0, 1.0], [2.0, 2.0], 1e-4)
    assert r2.shape == r.shape and np.all(r == 0.0)  # advance does not write into its input


def test_step_gives_advance_state_and_its_deflections():
    """step() (what a master's evaluations use) against advance() + deflections() over a
    varying load history: the same state bit for bit (the same operations, made lazily), and u
    = u_free + C P_end equal to the deflections to rounding: the bound is a few ulps of the sum
    of the magnitudes it adds up (sum_k |Re w_k x_k|), not of u itself, which cancels."""
    import pickle

    dyn = dynamic_multi_response(TABLE1, V, BOGIE)
    h = 8e-5
    loads = [(9.81e4 + 3e3 * math.sin(0.7 * k), 9.81e4 - 2e3 * math.cos(0.3 * k)) for k in range(60)]
    ref = new = dyn.initial(loads[0])
    for P_start, P_end in zip(loads, loads[1:]):
        for trial in ((P_end[0] + 50.0, P_end[1]), P_end):  # a rejected evaluation, then the accepted one
            state, u = dyn.step(new, P_start, trial, h)
        ref = dyn.advance(ref, P_start, P_end, h)
        np.testing.assert_array_equal(state.array(), ref)
        x = ref.view(np.complex128)
        bound = 8 * np.finfo(float).eps * np.bincount(dyn.dst, np.abs((dyn.weights * x).real), minlength=2)
        assert np.all(np.abs(np.array(u) - dyn.deflections(ref, P_end)) <= bound)
        new = state
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(new)), ref)  # an FMU state: the array
    with pytest.raises(ValueError, match="`P_end`"):
        dyn.step(new, loads[-1], (1.0, math.inf), h)


def test_two_wheel_run_matches_fixed_frame_observation():
    """Two loads applied suddenly to the rail at rest, one trailing by 2.5 m: u_i(t*) from the
    per-offset fits equals the fixed-frame modal deflection at the point the wheel is over at
    t* (track_model.observation: wavenumber modes, no moving frame, no fit).  Tolerance 5e-5
    alpha0 P (measured 1.0e-5): the step responses of the fits are good to ~1.5e-5 alpha0 each
    (self 1e-5, cross 1e-4 in H-inf); the observation to ~1e-7 (ring of 1000 m)."""
    h, n = 1e-4, 2500
    P = np.array([1e5, 8e4])
    u = _run(dynamic_multi_response(TABLE1, V, BOGIE), lambda t: P, h, n)
    steps = np.array([30, 200, 600, 1200, 2500])
    x_obs = np.r_[V * steps * h, V * steps * h - 2.5]  # under wheel 1, then under wheel 2
    t = np.arange(n + 1) * h
    obs = observe(TABLE1, V, BOGIE, t, np.tile(P, (t.size, 1)), x_obs, preload=False,
                  grid=RingGrid(length=1000.0, k_max_beta=20.0))
    got = obs.w[np.r_[steps, steps], np.arange(x_obs.size)]
    want = np.r_[u[steps, 0], u[steps, 1]]
    assert np.abs(got - want).max() <= 5e-5 * A0 * P[0]
