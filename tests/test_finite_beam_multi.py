"""Checks of the multi-oscillator finite-beam reference (tests/reference/finite_beam_multi.py).

The reference will be used to check the package's co-simulation of the dynamic two-wheel case
within 0.01 in w0_i / w_static and P_i / P0, so its own error must be well below that: these
tests measure it (time step, modes, beam length) and check the solver against closed forms, the
single-oscillator reference of Fig. 5 (wheelrail/report/finite_beam.py), moving steady states
computed by independent quadrature, and the limit of wheels far apart.  Each tolerance says
where it comes from.  The expensive runs are cached per module; the long convergence study is
marked slow and a cheap version runs by default.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from track_model.params import TrackParams
from vehicle_model.dense_solve import solve_small

from reference.finite_beam_multi import (
    MovingVehicle,
    _Law,
    _solve_contact,
    corrugation,
    multi_oscillator_reference,
    paper_chain,
    quasi_static_alpha_offset,
    reference_run,
    residual_flexibility_matrix,
    richardson,
    two_chains,
)
from wheelrail.report.finite_beam import (
    FIG5_REFERENCE_MAX,
    FIG5_REFERENCE_VALUES,
    fig5_normalised,
)

TABLE1 = TrackParams()
V = 100.0
G_EARTH = 9.81
P0 = (1125.0 + 2000.0 + 6875.0) * G_EARTH  #: static load of one paper chain [N]
C_H = 98.92e9
#: Error budget the reference is held to (the package is checked against it within 0.01).
REF_BUDGET = 2e-3


@functools.cache
def _alpha0(params: TrackParams = TABLE1, v: float = V) -> float:
    return quasi_static_alpha_offset(params, v, 0.0)


def _w_static() -> float:
    return P0 * _alpha0()


@functools.cache
def _corrugated_two_chain(dt: float, length: float | None = None, n_modes: int | None = None):
    """Fig. 8c's damped chain twice (a = 2.5 m), Hertz, Eq. 18 corrugation, from rest, 0.6 s."""
    res, info = reference_run(TABLE1, V, two_chains(2.5), 0.6, dt, contact="hertz", C_H=C_H,
                              irregularity=corrugation(), initial="rest", length=length,
                              n_modes=n_modes)
    return res, info


def _max_change(a, b) -> tuple[float, float]:
    """Max |change| of (P/P0, w0/w_static) between two runs, ``b`` on an integer-refined grid."""
    f = (b.t.size - 1) // (a.t.size - 1)
    assert (a.t.size - 1) * f == b.t.size - 1
    return (float(np.max(np.abs(a.P - b.P[:, ::f]))) / P0,
            float(np.max(np.abs(a.w0 - b.w0[:, ::f]))) / _w_static())


def _hertz_residual(res, vehicle: MovingVehicle, z: np.ndarray) -> float:
    """max |P - C_H xi_+^1.5| / P0 with xi = w_wheel - w0 - z recomputed from the outputs."""
    xi = res.q[list(vehicle.wheels)] - res.w0 - z
    return float(np.max(np.abs(res.P - C_H * np.clip(xi, 0.0, None) ** 1.5))) / P0


# ------------------------------------------------------------------------------------------
# alpha(0; v, xi) by quadrature
# ------------------------------------------------------------------------------------------
def _alpha_residues(params: TrackParams, v: float, xi: float) -> float:
    """Same integral by residues: xi >= 0 closes in the upper half plane, xi < 0 in the lower."""
    EI, K1 = params.E * params.I, params.G_P * params.H_P
    coeffs = np.array([EI, 0.0, K1 - params.rho * v * v, -1j * params.c * v, params.K0])
    roots = np.roots(coeffs)
    dD = np.polyval(np.polyder(coeffs), roots)
    terms = np.exp(1j * roots * xi) / dD
    val = 1j * np.sum(terms[roots.imag > 0]) if xi >= 0 else -1j * np.sum(terms[roots.imag < 0])
    return float(val.real)


@pytest.mark.parametrize("v", [0.0, 50.0, 100.0, 300.0])
@pytest.mark.parametrize("xi", [0.0, 0.7, 2.5, -2.5, 10.0, -10.0])
def test_alpha_offset_against_residues(v: float, xi: float) -> None:
    """Quadrature (QUADPACK, 1e-13) against residues of the quartic: 1e-9 of alpha(0)."""
    got = quasi_static_alpha_offset(TABLE1, v, xi)
    assert abs(got - _alpha_residues(TABLE1, v, xi)) <= 1e-9 * _alpha0(TABLE1, v)


def test_alpha_offset_hetenyi_and_asymmetry() -> None:
    """v = 0, K1 = 0, c = 0: w(xi)/w(0) = e^{-b|xi|}(cos b|xi| + sin b|xi|), w(0) = b/(2 K0)
    (Hetenyi); with damping and v > 0 the trailing side (xi < 0) is deflected more."""
    p = TrackParams(G_P=0.0, c=0.0)
    beta = (p.K0 / (4.0 * p.E * p.I)) ** 0.25
    w0 = beta / (2.0 * p.K0)
    for xi in (0.0, 0.5, 2.5, -2.5, 6.0):
        b = beta * abs(xi)
        want = w0 * math.exp(-b) * (math.cos(b) + math.sin(b))
        assert abs(quasi_static_alpha_offset(p, 0.0, xi) - want) <= 1e-10 * w0
    assert quasi_static_alpha_offset(TABLE1, V, -2.5) > quasi_static_alpha_offset(TABLE1, V, 2.5)
    assert quasi_static_alpha_offset(TABLE1, 0.0, -2.5) == pytest.approx(
        quasi_static_alpha_offset(TABLE1, 0.0, 2.5), rel=1e-10)


# ------------------------------------------------------------------------------------------
# building blocks
# ------------------------------------------------------------------------------------------
def test_residual_flexibility_against_direct_sum() -> None:
    """R_ij (midpoint integral, image term dropped) against (2/L) sum_{N<n<N+2e6} sin sin / s_n
    at contacts near mid-span: 1e-3 of R_ii (the dropped image term alternates in n and is
    ~ 3 pi / (2 L k_N) = 4e-4 R_ii; the tail beyond the sum is ~1e-8)."""
    L, N = 1082.5, 4330
    a = np.array([0.0, 1.8, 2.5])
    R = residual_flexibility_matrix(TABLE1, L, N, a)
    x = 0.5 * L + 0.123 - a
    EI, K1 = TABLE1.E * TABLE1.I, TABLE1.G_P * TABLE1.H_P
    Rd = np.zeros((3, 3))
    for n0 in range(N + 1, N + 2_000_001, 250_000):
        k = np.arange(n0, min(n0 + 250_000, N + 2_000_001)) * (math.pi / L)
        S = np.sin(np.outer(x, k))
        Rd += (2.0 / L) * (S / ((EI * k * k + K1) * k * k + TABLE1.K0)) @ S.T
    assert np.max(np.abs(R - Rd)) <= 1e-3 * R[0, 0]
    assert abs(R[1, 2]) > 0.2 * R[0, 0]  # the cross term is not negligible for close contacts


def test_contact_solver_complementarity() -> None:
    """Hertz solve from poor starting points, with some contacts lost: P >= 0, P = C_H xi^1.5
    where xi > 0 and P = 0 where xi <= 0, xi = s - A P to 1e-12 of max|s| (the stated
    CONTACT_RTOL, with a margin for round-off)."""
    rng = np.random.default_rng(1)
    law = _Law("hertz", C_H, 1.5e9)
    lost = 0
    for trial in range(200):
        n = int(rng.integers(1, 5))
        Q = rng.normal(size=(n, n))
        A = (Q @ Q.T + n * np.eye(n)) * 10.0 ** rng.uniform(-11, -7)
        s = rng.normal(size=n) * 10.0 ** rng.uniform(-5, -2)
        xi0 = rng.normal(size=n) * 10.0 ** rng.uniform(-6, -1)
        P, xi, _ = _solve_contact(law, s, A, xi0)
        scale = float(np.max(np.abs(s)))
        assert np.all(P >= 0.0)
        assert np.max(np.abs(xi - (s - A @ P))) <= 1e-12 * scale
        assert np.allclose(P, C_H * np.clip(xi, 0.0, None) ** 1.5, rtol=1e-13, atol=0.0)
        lost += int(np.count_nonzero(P == 0.0))
        if n == 1:
            assert (P[0] == 0.0) == (s[0] <= 0.0)
    assert lost > 50  # the trials do exercise loss of contact
    x = solve_small([[0.0, 2.0], [3.0, 1.0]], [4.0, 5.0])  # needs the pivot swap
    assert x == pytest.approx([1.0, 2.0], rel=1e-15)


def test_vehicles_and_irregularity() -> None:
    """paper_chain: static load P0 on the wheel ("wheel") or m_i g ("each"), a free chain
    (K 1 = 0); two_chains is block diagonal with wheels (0, 3); Eq. 18 as printed."""
    M, C, K, G = paper_chain()
    assert np.allclose(K @ np.ones(3), 0.0) and np.allclose(C @ np.ones(3), 0.0)
    assert G[0] == pytest.approx(P0) and np.all(G[1:] == 0.0)
    assert np.allclose(paper_chain(gravity="each")[3], np.array([1125.0, 2000.0, 6875.0]) * G_EARTH)
    veh = two_chains(2.5)
    assert veh.wheels == (0, 3) and veh.trailing == (0.0, 2.5)
    assert np.all(veh.K[:3, 3:] == 0.0) and np.allclose(veh.M[3:, 3:], M)
    z = corrugation()
    x = np.array([19.9, 20.0, 20.25, 20.5, 40.0, 40.1])
    assert np.allclose(z(x), [0.0, 0.0, -0.175e-3, -0.35e-3, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(contact="rigid"), "contact"),
        (dict(initial="moving"), "initial"),
        (dict(v=700.0), "v_cr"),
        (dict(dt=-1e-4), "dt"),
        (dict(length=3.0), "length"),
    ],
)
def test_bad_arguments(kwargs: dict, word: str) -> None:
    args = dict(params=TABLE1, v=V, vehicle=two_chains(), t_end=0.01, dt=1e-4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        multi_oscillator_reference(**args)


def test_bad_vehicle() -> None:
    M, C, K, G = paper_chain()
    with pytest.raises(ValueError, match="trailing"):
        MovingVehicle(M, C, K, G, (0,), (1.0,))
    with pytest.raises(ValueError, match="wheels"):
        MovingVehicle(M, C, K, G, (3,), (0.0,))
    with pytest.raises(ValueError, match="M"):
        MovingVehicle(np.zeros((3, 3)), C, K, G, (0,), (0.0,))


# ------------------------------------------------------------------------------------------
# one oscillator: the Fig. 5 single-mass case of wheelrail/report/finite_beam.py
# ------------------------------------------------------------------------------------------
@functools.cache
def _fig5_run():
    """Fig. 5 (G_P = 0): mass m1 on a spring k1 whose massless end stays on the rail, i.e. a
    one-DOF vehicle (K = 0, G = m1 g) with the bilateral linear contact k_c = k1."""
    m1, k1 = 1125.0, 6.3e6
    veh = MovingVehicle(np.array([[m1]]), np.zeros((1, 1)), np.zeros((1, 1)),
                        np.array([m1 * G_EARTH]), (0,), (0.0,))
    p = TrackParams(G_P=0.0)
    res = multi_oscillator_reference(p, V, veh, 0.6, 2.5e-5, contact="linear", k_c=k1)
    return res, m1 * G_EARTH * quasi_static_alpha_offset(p, V, 0.0)


def test_fig5_single_mass_reproduced() -> None:
    """Against finite_beam.py's converged table (error ~2e-5) and its default run over the
    whole history (error ~2e-5): 1e-4 in w_bar, finite_beam's stated accuracy.  Measured:
    <= 7e-6 at the tabulated times, 1.6e-5 (w0) and 3.9e-5 (w1) over the history at
    dt = 2.5e-5 s (1e-4 at 5e-5 s: the second-order phase drift of the ringing)."""
    res, ws = _fig5_run()
    h = res.t[1]
    for t, (w0_bar, w1_bar) in FIG5_REFERENCE_VALUES.items():
        j = int(round(t / h))
        assert abs(res.w0[0, j] / ws - w0_bar) <= 2e-5
        assert abs(res.q[0, j] / ws - w1_bar) <= 2e-5
    assert np.max(res.w0[0]) / ws == pytest.approx(FIG5_REFERENCE_MAX[0], abs=1e-4)
    assert np.max(res.q[0]) / ws == pytest.approx(FIG5_REFERENCE_MAX[1], abs=1e-4)
    t, w0_bar, w1_bar = fig5_normalised()
    f = int(round(t[1] / h))
    assert np.max(np.abs(res.w0[0, ::f] / ws - w0_bar)) <= 1e-4
    assert np.max(np.abs(res.q[0, ::f] / ws - w1_bar)) <= 1e-4


def test_single_chain_hertz_static_start_is_steady() -> None:
    """The paper's chain on Hertz contact started in its moving steady state stays there:
    P = P0 and w0 = P0 alpha(0; v, 0) (independent quadrature) to 1e-5 (modal truncation ~1e-5
    with the residual flexibility, trapezoidal error of the steady modal motion (k v h)^2/12)."""
    veh = MovingVehicle(*paper_chain(), (0,), (0.0,))
    res = multi_oscillator_reference(TABLE1, V, veh, 0.2, 1e-4, initial="static")
    assert np.max(np.abs(res.P / P0 - 1.0)) <= 1e-5
    assert np.max(np.abs(res.w0 / _w_static() - 1.0)) <= 1e-5
    assert _hertz_residual(res, veh, np.zeros_like(res.P)) <= 1e-10


# ------------------------------------------------------------------------------------------
# two constant loads: steady deflection = sum_j alpha(0; v, xi_i - xi_j) P_j
# ------------------------------------------------------------------------------------------
def _two_loads(c_v: float) -> tuple[MovingVehicle, np.ndarray, np.ndarray]:
    """Two heavy one-DOF vehicles (5 t and 7.5 t, optional dashpot c_v [N s/m] to a fixed
    reference) in permanent contact, a = 2.5 m; their steady loads are G; expected steady
    deflections from the quadrature."""
    m, a = np.array([5000.0, 7500.0]), 2.5
    G = m * G_EARTH
    veh = MovingVehicle(np.diag(m), np.diag(c_v * m / m[0]), np.zeros((2, 2)), G, (0, 1), (0.0, a))
    al = {x: quasi_static_alpha_offset(TABLE1, V, x) for x in (0.0, a, -a)}
    want = np.array([al[0.0] * G[0] + al[a] * G[1], al[-a] * G[0] + al[0.0] * G[1]])
    return veh, G, want


def test_two_constant_loads_static_start() -> None:
    """Started in the moving steady state (modal particular solution), the deflections stay
    at the quadrature values to 1e-5 (measured 1e-6) over 0.3 s."""
    veh, G, want = _two_loads(0.0)
    res = multi_oscillator_reference(TABLE1, V, veh, 0.3, 2e-4, contact="permanent",
                                     initial="static")
    assert np.max(np.abs(res.w0 / want[:, None] - 1.0)) <= 1e-5
    assert np.max(np.abs(res.P / G[:, None] - 1.0)) <= 1e-4


def test_two_constant_loads_from_rest_settle() -> None:
    """From rest with dashpots near critical damping of the vehicle-on-track mode, after 1 s
    the transients (foundation damping e^{-13 t}, the dashpots) have gone: the deflections are
    the quadrature sums to 1e-5 (measured 4e-7), and with equal loads the trailing wheel would
    be the more deflected (alpha(-a) > alpha(a))."""
    veh, G, want = _two_loads(6e5)
    res = multi_oscillator_reference(TABLE1, V, veh, 1.0, 2e-4, contact="permanent")
    late = res.t >= 0.9
    assert np.max(np.abs(res.w0[:, late] / want[:, None] - 1.0)) <= 1e-5
    assert np.max(np.abs(res.P[:, -1] / G - 1.0)) <= 2e-3  # dashpot creep c_v q' decays slower


# ------------------------------------------------------------------------------------------
# two oscillators far apart reproduce the single-oscillator runs
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("initial", ["rest", "static"])
def test_far_apart_reproduces_single(initial: str) -> None:
    """Chains 200 m apart (the default beam grows to 1280 m) against single-chain runs: the
    leader (corrugated) against the corrugated single run, the trailer (still short of the
    corrugation at t = 0.6 s) against the uncorrugated one.  What is left is the physical
    cross effect of fast, weakly damped bending waves (c_g ~ 1-2.5 km/s cover 200 m in
    ~0.1 s, attenuated only by e^{-13 tau}): measured 2.7e-5..7e-5 in w0/w_static and
    2.4e-4..2.7e-3 in P/P0, the same at dt/2 (so not numerical), ten times less at 400 m.
    Tolerances: 2e-4 in w0/w_static, 5e-3 in P/P0; before any wave can have crossed
    (t < 0.015 s) the runs agree to 1e-6."""
    dt = 5e-5
    far = two_chains(200.0)
    single = MovingVehicle(*paper_chain(), (0,), (0.0,))
    kw = dict(contact="hertz", C_H=C_H, initial=initial)
    r2 = multi_oscillator_reference(TABLE1, V, far, 0.6, dt, irregularity=corrugation(), **kw)
    r1 = multi_oscillator_reference(TABLE1, V, single, 0.6, dt, irregularity=corrugation(), **kw)
    r0 = multi_oscillator_reference(TABLE1, V, single, 0.6, dt, **kw)
    ws = _w_static()
    early = r2.t < 0.015
    for (row, ref) in ((0, r1), (1, r0)):
        assert np.max(np.abs(r2.w0[row] - ref.w0[0])) / ws <= 2e-4
        assert np.max(np.abs(r2.P[row] - ref.P[0])) / P0 <= 5e-3
        assert np.max(np.abs(r2.P[row, early] - ref.P[0, early])) / P0 <= 1e-6


# ------------------------------------------------------------------------------------------
# the corrugated two-chain case (Fig. 8c's vehicle twice, a = 2.5 m): convergence
# ------------------------------------------------------------------------------------------
def test_two_chain_dt_convergence() -> None:
    """Second order in dt: halving 2.5e-5 -> 1.25e-5 s changes P/P0 by 1.66e-3 and w0/w_static
    by 2.1e-5 (the 789 Hz rail mode trapped between the wheels drifts in phase); the change
    ratio to the next halving is 3.9 (slow test), so the error at 1.25e-5 s is ~ change/3
    = 5.7e-4 << REF_BUDGET, and Richardson of the pair is better still (2e-4)."""
    coarse, _ = _corrugated_two_chain(2.5e-5)
    fine, _ = _corrugated_two_chain(1.25e-5)
    dP, dw = _max_change(coarse, fine)
    assert dP <= 2.5e-3 and dw <= 5e-5
    assert dP / 3.0 <= 0.5 * REF_BUDGET
    rich = richardson(coarse, fine)
    dPr, _ = _max_change(rich, fine)
    assert dPr == pytest.approx(dP / 3.0, rel=0.05)  # (4 f - c)/3 - f = (f - c)/3
    z = np.vstack([corrugation()(V * fine.t - a) for a in (0.0, 2.5)])
    assert _hertz_residual(fine, two_chains(2.5), z) <= 1e-10  # contact exact at each step


def test_two_chain_modes_and_length() -> None:
    """Space discretisation at dt = 5e-5 s (its error is nearly independent of dt): 1.5x the
    modes (k_max 4 pi -> 6 pi rad/m) and 1.5x the beam length (ends 510 m -> 830 m away)
    change P/P0 by <= 2e-5 and w0/w_static by <= 1e-6 (measured 1.6e-5 and 2.2e-5 at
    dt = 2.5e-5); tolerance 1e-4 = REF_BUDGET / 20."""
    base, info = _corrugated_two_chain(5e-5)
    more_modes, _ = _corrugated_two_chain(5e-5, n_modes=int(1.5 * info["n_modes"]))
    longer, _ = _corrugated_two_chain(5e-5, length=1.5 * info["length"],
                                      n_modes=int(1.5 * info["n_modes"]))
    for other in (more_modes, longer):
        dP, dw = _max_change(base, other)
        assert dP <= 1e-4 and dw <= 1e-5


def test_two_chain_converged_values() -> None:
    """Converged (Richardson of dt = 6.25e-6 / 3.125e-6 s, slow test) maxima at the start
    transient: P/P0 1.3525 (leader, t = 0.0737 s), 1.3817 (trailer, 0.0711 s); w0/w_static
    1.9065, 1.9398.  No loss of contact: min P/P0 after the start 0.824 / 0.835, in the
    corrugation 0.900 / 0.879.  The run at 1.25e-5 s matches to 1e-3."""
    res, info = _corrugated_two_chain(1.25e-5)
    ws = _w_static()
    assert np.max(res.P, axis=1) / P0 == pytest.approx([1.35249, 1.38175], abs=1e-3)
    assert np.max(res.w0, axis=1) / ws == pytest.approx([1.90653, 1.93978], abs=1e-3)
    assert np.all(res.P[:, res.t > 0.05] > 0.8 * P0)


def test_contact_loss_is_handled() -> None:
    """A 4 mm corrugation makes a single chain leave the rail (two flights, near t = 0.227 s and
    0.267 s; the paper's 0.35 mm does not, see test_two_chain_converged_values): P = 0 on a set
    of steps, the Hertz law holds at every step to 1e-10 P0, and dt -> dt/2 moves the force
    history by less than 5e-3 P0 (measured 1.7e-3, then 5.7e-4: still second order)."""
    veh = MovingVehicle(*paper_chain(), (0,), (0.0,))
    irr = corrugation(e=4e-3)
    runs = [multi_oscillator_reference(TABLE1, V, veh, 0.3, dt, irregularity=irr)
            for dt in (5e-5, 2.5e-5)]
    for res in runs:
        assert np.count_nonzero(res.P[0, res.t > 0.01] == 0.0) > 10
        assert _hertz_residual(res, veh, irr(V * res.t)[None, :]) <= 1e-10
    assert _max_change(*runs)[0] <= 5e-3


@pytest.mark.slow
@pytest.mark.timeout(3600)  # [s] five two-chain reference runs down to dt = 6.25e-6 s: beyond the default 600 s
def test_two_chain_convergence_study() -> None:
    """dt = 5e-5 ... 3.125e-6 s: changes 6.3e-3, 1.66e-3, 4.3e-4, 1.1e-4 in P/P0 (ratios 3.8,
    3.9, 4.0) and 8.1e-5, 2.1e-5, 5.5e-6, 1.4e-6 in w0/w_static; 2x modes and 2x length at
    2.5e-5 s change P/P0 by 2.3e-5 and 2.2e-5."""
    runs = [_corrugated_two_chain(dt)[0] for dt in (2.5e-5, 1.25e-5, 6.25e-6)]
    changes = [_max_change(a, b) for a, b in zip(runs[:-1], runs[1:])]
    ratio = changes[0][0] / changes[1][0]
    assert 3.5 <= ratio <= 4.5
    assert changes[1][0] <= 6e-4 and changes[1][1] <= 1e-5
    base, info = _corrugated_two_chain(2.5e-5)
    for kw in (dict(n_modes=2 * info["n_modes"]),
               dict(length=2 * info["length"], n_modes=2 * info["n_modes"])):
        dP, dw = _max_change(base, _corrugated_two_chain(2.5e-5, **kw)[0])
        assert dP <= 1e-4 and dw <= 1e-5
