"""Self-consistency of the independent monolithic reference (tests/reference/monolithic.py).

Nothing here touches the package's physics: the reference is checked against closed forms,
conservation laws, equilibrium and its own tolerance refinement.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import linalg

from reference.monolithic import (
    C_H_TABLE1, K_TABLE1, M_TABLE1, PAPER_CASES, RefTrack, alpha0_quad, alpha0_residues,
    chain_matrices, contact_energy, corrugation_z, gravity_vector, hertz_solve, paper_case,
    reference_run, static_state,
)

T_GRID = np.linspace(0.0, 0.6, 1201)  # 0.5 ms


@pytest.fixture(scope="module")
def cases() -> dict[str, dict]:
    """The six paper panels, computed once."""
    return {name: reference_run(**paper_case(name), t_eval=T_GRID) for name in PAPER_CASES}


# ------------------------------------------------------------------ track receptance
def test_alpha0_quadrature_matches_residues() -> None:
    a_q = alpha0_quad()
    a_r = alpha0_residues()
    # two evaluations of the same integral, quadrature and residues: measured 7.8e-15 relative on
    # three BLAS kernels (Haswell, Sandybridge, Nehalem); abs=0, alpha0 ~ 5e-8 m/N
    assert a_q == pytest.approx(a_r, rel=1e-10, abs=0)
    # Table 1 at 100 m/s: track spring 1/alpha0 ~ 1.92e7 N/m, w_static ~ 5.1 mm
    assert 1.0 / a_q == pytest.approx(1.9215556e7, rel=1e-6)


def test_alpha0_static_winkler_limit() -> None:
    """v = 0, K1 = 0, c = 0: alpha0 = beta / (2 K0), beta = (K0/(4 EI))^(1/4)."""
    tr = RefTrack(G_P=0.0, c=0.0)
    beta = (tr.K0 / (4.0 * tr.EI)) ** 0.25
    assert alpha0_quad(tr, 0.0) == pytest.approx(beta / (2.0 * tr.K0), rel=1e-10, abs=0)  # measured 2e-16


# ------------------------------------------------------------------ building blocks
@pytest.mark.parametrize("s", [1e-14, 1e-10, 1e-7, 1e-5, 1e-4, 5.2e-3, 2e-2, 1e-1])
def test_hertz_solve_residual(s: float) -> None:
    a0 = alpha0_quad()
    P, xi = hertz_solve(s, a0, C_H_TABLE1)
    # Newton to |dy| <= 1e-15 y: residuals of a few roundings (measured 1.5e-16 and 5e-16 relative);
    # abs=0, since s and P go down to 1e-14 m and 1e-10 N
    assert P == pytest.approx(C_H_TABLE1 * xi ** 1.5, rel=1e-14, abs=0)
    assert xi + a0 * P == pytest.approx(s, rel=1e-13, abs=0)
    assert hertz_solve(-s, a0, C_H_TABLE1) == (0.0, 0.0)


def test_corrugation_profile() -> None:
    corr = (0.35e-3, 20.0, 40.0, 1.0)
    x = np.array([0.0, 19.99, 20.0, 20.25, 20.5, 39.5, 40.0, 40.01])
    z = corrugation_z(x, corr)
    assert z[0] == z[1] == z[-1] == 0.0
    assert z[2] == pytest.approx(0.0, abs=1e-18)
    # the cosine's argument (~130 rad) rounds to ~3e-14 rad: measured 1e-14 relative; abs=0, z ~ 1e-4 m
    assert z[3] == pytest.approx(-0.175e-3, rel=1e-12, abs=0)
    assert z[4] == pytest.approx(-0.35e-3, rel=1e-12, abs=0)  # raised rail surface (z positive down)
    assert np.all(z <= 0.0)


# ------------------------------------------------------------------ closed forms
def test_single_mass_permanent_exact_cosine() -> None:
    """Wheel alone on the track spring 1/alpha0, sudden load m g: w = m g alpha0 (1 - cos wt)."""
    m = (1125.0,)
    t = np.linspace(0.0, 0.6, 601)
    r = reference_run(m, (), (), contact="permanent", t_eval=t)
    omega = 1.0 / math.sqrt(r["alpha0"] * m[0])
    exact = 1.0 - np.cos(omega * t)
    # the integrator's global error at rtol 1e-10 (measured 2.6e-14; 1e-9 is a bound on it, not round-off)
    np.testing.assert_allclose(r["w_bar"], exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r["x"][0] / r["w_static"], exact, rtol=0, atol=1e-9)
    assert r["w_bar"].max() == pytest.approx(2.0, abs=1e-4)


def test_single_mass_linear_contact_exact_cosine() -> None:
    """Linear contact k_c in series with 1/alpha0: w0 = P alpha0, P = P0 (1 - cos wt)."""
    m = (1125.0,)
    k_c = 1.5e9
    t = np.linspace(0.0, 0.3, 301)
    r = reference_run(m, (), (), contact="linear", k_c=k_c, t_eval=t)
    k_eff = 1.0 / (r["alpha0"] + 1.0 / k_c)
    exact = 1.0 - np.cos(math.sqrt(k_eff / m[0]) * t)
    np.testing.assert_allclose(r["P_bar"], exact, rtol=0, atol=1e-9)  # as above (measured 1.1e-14)


def _linear_permanent_exact(m, k, c, t: np.ndarray, alpha0: float) -> np.ndarray:
    """Exact response from rest of M x'' + C x' + (K + e0 e0^T/alpha0) x = P0 e0 (state space)."""
    M, C, K = chain_matrices(m, k, c)
    n = len(m)
    Kt = K.copy()
    Kt[0, 0] += 1.0 / alpha0
    G = gravity_vector(m, "wheel")
    xs = np.linalg.solve(Kt, G)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kt, -Minv @ C]])
    y_s = np.concatenate((xs, np.zeros(n)))
    d0 = -y_s
    return np.array([y_s + linalg.expm(A * ti) @ d0 for ti in t]).T[:n]


@pytest.mark.parametrize("name", ["fig7a", "fig8a"])
def test_permanent_contact_matches_exact_linear_solution(cases, name: str) -> None:
    kw = paper_case(name)
    r = cases[name]
    t = T_GRID[::20]
    x_ex = _linear_permanent_exact(kw["m"], kw["k"], kw["c"], t, r["alpha0"])
    np.testing.assert_allclose(r["x"][:, ::20] / r["w_static"], x_ex / r["w_static"], rtol=0, atol=1e-8)


def test_undamped_permanent_swings_between_zero_and_two(cases) -> None:
    wb = cases["fig7a"]["w_bar"]
    assert wb[0] == 0.0
    assert 1.9 < wb.max() < 2.05
    assert wb[T_GRID > 0.05].min() < 0.05  # rings back to (almost) unloaded, for ever
    # damped: overshoot is smaller
    assert cases["fig8a"]["w_bar"].max() < 1.6


# ------------------------------------------------------------------ conservation / equilibrium
def test_energy_conserved_undamped_hertz(cases) -> None:
    """fig7b: kinetic + suspension + Hertz + track-spring energy - work of P0 is constant."""
    r = cases["fig7b"]
    kw = paper_case("fig7b")
    M, _, K = chain_matrices(kw["m"], kw["k"], kw["c"])
    G = gravity_vector(kw["m"], "wheel")
    x, xd = r["x"], r["xd"]
    E = (0.5 * np.einsum("it,ij,jt->t", xd, M, xd) + 0.5 * np.einsum("it,ij,jt->t", x, K, x)
         - G @ x + contact_energy(r["P"], r["xi"], "hertz", r["alpha0"], C_H_TABLE1, 0.0))
    scale = r["P0"] * r["w_static"]
    assert np.abs(E - E[0]).max() / scale < 1e-9


@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_heavy_damping_reaches_static_equilibrium(gravity: str) -> None:
    t = np.linspace(0.0, 3.0, 301)
    r = reference_run(c=(1e5, 1e5), contact="hertz", gravity=gravity, t_end=3.0, t_eval=t,
                      max_step=5e-3)
    assert abs(r["w_bar"][-1] - 1.0) < 1e-8
    assert abs(r["P_bar"][-1] - 1.0) < 1e-8
    xs = static_state(M_TABLE1, K_TABLE1, gravity_vector(M_TABLE1, gravity), "hertz",
                      r["alpha0"], C_H_TABLE1, 0.0)
    np.testing.assert_allclose(r["x"][:, -1] / r["w_static"], xs / r["w_static"], atol=1e-8)


@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_static_initial_state_stays_static(gravity: str) -> None:
    t = np.linspace(0.0, 0.2, 201)
    r = reference_run(contact="hertz", gravity=gravity, initial="static", t_end=0.2, t_eval=t)
    # an equilibrium start stays put to round-off (measured 3e-16 of w_static and 2e-18 m)
    np.testing.assert_allclose(r["w_bar"], 1.0, atol=1e-10)
    np.testing.assert_allclose(r["x"] - r["x"][:, :1], 0.0, atol=1e-9 * r["w_static"])


# ------------------------------------------------------------------ tolerance study
@pytest.mark.parametrize("name", ["fig7c", "fig8c"])
def test_tolerance_refinement(cases, name: str) -> None:
    base = cases[name]
    # the same run at tighter integrator tolerances: the difference bounds the base run's error
    fine = reference_run(**paper_case(name), t_eval=T_GRID, rtol=5e-11, atol=5e-15)
    assert np.abs(fine["w_bar"] - base["w_bar"]).max() < 1e-7
    assert np.abs(fine["x"] - base["x"]).max() / base["w_static"] < 1e-7
    assert np.abs(fine["P_bar"] - base["P_bar"]).max() < 1e-7


def test_method_independence_fig7c(cases) -> None:
    """A different integrator (LSODA, multistep, looser max_step) agrees with DOP853."""
    other = reference_run(**paper_case("fig7c"), t_eval=T_GRID, method="LSODA", max_step=1e-3)
    assert np.abs(other["w_bar"] - cases["fig7c"]["w_bar"]).max() < 1e-6


# ------------------------------------------------------------------ contact loss
def test_paper_corrugation_keeps_contact_against_quasistatic_track(cases) -> None:
    """Finding: with w0 = alpha0 P the Eq. 18 corrugation (e = 0.35 mm, raised surface) only
    adds compression (z <= 0) and the wheel (~24 Hz on the series track+Hertz spring) barely
    responds at 100 Hz, so fig7c/fig8c never lose contact.  The paper's loss at t = 0.2 s
    must come from its dynamic track (rail inertia), which this quasi-static model lacks."""
    for name, floor in (("fig7c", 0.02), ("fig8c", 0.8)):
        r = cases[name]
        assert r["loss_intervals"] == []
        window = (T_GRID >= 0.2) & (T_GRID <= 0.4)
        assert r["P_bar"][window].min() > floor
    for name in ("fig7a", "fig7b", "fig8a", "fig8b"):
        assert cases[name]["loss_intervals"] == []


def test_contact_loss_events_deep_corrugation() -> None:
    """e = 2 mm on the undamped vehicle: the wheel flies; events bracket P = 0 exactly."""
    kw = paper_case("fig7c")
    kw["corrugation"] = (2e-3, 20.0, 40.0, 1.0)
    t = np.linspace(0.0, 0.6, 24001)  # 25 us
    r = reference_run(**kw, t_eval=t)
    li = r["loss_intervals"]
    assert len(li) >= 1
    in_air = np.zeros_like(t, dtype=bool)
    for ta, tb in li:
        assert 0.2 < ta < tb < 0.4
        in_air |= (t > ta) & (t < tb)
    s = r["x"][0] - r["z"]
    assert np.all(r["P"][in_air] == 0.0) and np.all(s[in_air] < 0.0)
    margin = np.zeros_like(in_air)
    for ta, tb in li:
        margin |= (t > ta - 5e-5) & (t < tb + 5e-5)
    assert np.all(r["P"][(~margin) & (t > 1e-3)] > 0.0)
    # event times converge under tolerance refinement
    fine = reference_run(**kw, t_eval=t[::100], rtol=1e-12, atol=1e-16)
    assert len(fine["loss_intervals"]) == len(li)
    # event times root-found to the integrator's accuracy (measured 1.6e-12 s)
    np.testing.assert_allclose(np.array(fine["loss_intervals"]), np.array(li), rtol=0, atol=1e-9)
