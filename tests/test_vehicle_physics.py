"""Physics of vehicle_model against independent references (issue 2, points 5 and 6).

* chain matrices against the element-by-element assembly of Fig. 2 / Eqs. 8–10;
* sprung-mass frequencies against the hand-derived 2-DOF closed form, modal invariants,
  classical damping against the Caughey–O'Kelly criterion;
* the Newmark time response of the full coupled equations against scipy's solve_ivp
  (DOP853, rtol 1e-11) on the same equations with the contact law in the right-hand side;
* the implicit contact solve against a 60-digit Decimal Newton solve;
* initial states against closed-form static equilibria.
"""
from __future__ import annotations

import math
from decimal import Decimal, localcontext
from typing import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vehicle_model.vehicle import VehicleSetup
from vehicle_model.contact import contact_force, solve_implicit_contact, static_compression
from vehicle_model.linear import LinearVehicle, chain_vehicle
from vehicle_model.modal import sprung_modal_analysis
from vehicle_model.newmark import NewmarkStepper, VehicleState, initial_state, rest_state, static_state
from vehicle_model.params import ChainParams, ContactLaw, ContactParams, Gravity, InitialState, parse_enum

M_T1 = (1125.0, 2000.0, 6875.0)
K_T1 = (6.3e6, 390e3)
C_T1 = (23e3, 20e3)
C_H_T1 = 98.92e9
G = 9.81
EPS = np.finfo(float).eps

#: Chains of N = 1, 2, 3, 5 masses (Table 1 first, then made-up values).
CHAINS = {
    1: ((1125.0,), (), ()),
    2: ((1125.0, 8875.0), (6.3e6,), (23e3,)),
    3: (M_T1, K_T1, C_T1),
    5: ((1125.0, 2000.0, 6875.0, 500.0, 300.0), (6.3e6, 390e3, 1e5, 2e4), (23e3, 20e3, 1e3, 0.0)),
}


def chain(n: int = 3, gravity: str = "wheel") -> ChainParams:
    m, k, c = CHAINS[n]
    return ChainParams(m=m, k=k, c=c, g=G, gravity=gravity)


# ------------------------------------------------------------------ chain matrices
@pytest.mark.parametrize("gravity", ["wheel", "each"])
@pytest.mark.parametrize("n", sorted(CHAINS))
def test_chain_matrices_structure_and_loads(n: int, gravity: str) -> None:
    params = chain(n, gravity)
    m, k, c = CHAINS[n]
    veh = chain_vehicle(params)
    K_exp, C_exp = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):  # row i: spring/dashpot i-1 below (to mass i-1), i above (to mass i+1)
        if i > 0:
            K_exp[i, i] += k[i - 1]
            K_exp[i, i - 1] = -k[i - 1]
            C_exp[i, i] += c[i - 1]
            C_exp[i, i - 1] = -c[i - 1]
        if i < n - 1:
            K_exp[i, i] += k[i]
            K_exp[i, i + 1] = -k[i]
            C_exp[i, i] += c[i]
            C_exp[i, i + 1] = -c[i]
    assert veh.n == n and veh.wheel == 0
    assert np.array_equal(veh.M, np.diag(m))
    assert np.array_equal(veh.K, K_exp) and np.array_equal(veh.C, C_exp)
    assert np.array_equal(veh.K, veh.K.T) and np.array_equal(veh.C, veh.C.T)
    # a free chain: rigid-body translation costs no force, every other mode does
    assert np.allclose(veh.K @ np.ones(n), 0.0, atol=0.0) and np.allclose(veh.C @ np.ones(n), 0.0, atol=0.0)
    lam = np.linalg.eigvalsh(veh.K)
    assert abs(lam[0]) <= 1e-9 * max(lam[-1], 1.0) and (n == 1 or lam[1] > 0)
    # loads: sums of <= 5 positive products g m_i, no BLAS: a few roundings whatever the order
    # (measured: exact)
    P0 = sum(m) * G
    assert params.P0 == pytest.approx(P0, rel=1e-15)
    assert veh.total_load == pytest.approx(P0, rel=1e-14)
    if gravity == "wheel":  # Eq. 8: the whole static load at the wheel, sprung masses weightless
        assert veh.G[0] == pytest.approx(P0, rel=1e-15) and np.all(veh.G[1:] == 0.0)
    else:
        assert np.array_equal(veh.G, np.array(m) * G)
    assert np.array_equal(veh.e_w, np.eye(n)[0])
    assert not veh.M.flags.writeable and not veh.K.flags.writeable


def test_table1_chain_defaults() -> None:
    p = ChainParams()
    assert (p.m, p.k, p.c, p.g, p.gravity) == (M_T1, K_T1, C_T1, 9.81, Gravity.WHEEL)
    assert p.P0 == pytest.approx(98.1e3, rel=1e-12)  # decimals that are no doubles: a few roundings
    ct = ContactParams()
    assert ct.law is ContactLaw.HERTZ and ct.C_H == C_H_T1


# ------------------------------------------------------------------ modal analysis
def two_dof_omegas(m2: float, m3: float, k1: float, k2: float) -> tuple[float, float]:
    """Hand derivation, wheel fixed: det([[k1+k2, -k2], [-k2, k2]] - w^2 diag(m2, m3)) = 0
    => w^4 - (A) w^2 + k1 k2/(m2 m3) = 0, A = (k1+k2)/m2 + k2/m3."""
    A = (k1 + k2) / m2 + k2 / m3
    disc = math.sqrt(A * A - 4.0 * k1 * k2 / (m2 * m3))
    return math.sqrt(0.5 * (A - disc)), math.sqrt(0.5 * (A + disc))


def test_sprung_frequencies_match_two_dof_closed_form() -> None:
    """Table 1 chain, N = 3: ~1.16 Hz (car body) and ~9.21 Hz (bogie); 1e-12 relative
    (the closed form's cancellation in A - disc costs ~A/w1^2 ~ 1e2 ulps at most)."""
    modal = sprung_modal_analysis(chain_vehicle(chain(3)))
    w1, w2 = two_dof_omegas(M_T1[1], M_T1[2], K_T1[0], K_T1[1])
    assert modal.omega == pytest.approx([w1, w2], rel=1e-12)
    assert modal.frequencies_hz == pytest.approx(np.array([w1, w2]) / (2.0 * math.pi), rel=1e-12)
    assert modal.frequencies_hz == pytest.approx([1.163, 9.210], abs=1e-3)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_modes_are_mass_normalised_eigenvectors(n: int) -> None:
    veh = chain_vehicle(chain(n))
    m, k = veh.M[1:, 1:], veh.K[1:, 1:]
    modal = sprung_modal_analysis(veh)
    Phi, w2 = modal.Phi, modal.omega**2
    assert Phi.shape == (n - 1, n - 1) and np.all(np.diff(modal.omega) > 0)
    # eigh of the sprung pencil (k, m), n - 1 <= 4: backward stable, so the mass normalisation is
    # off by ~n eps kappa(m) (kappa(m) <= 23) and the residuals are ~n eps |k| |Phi|^2; measured at
    # most 1.1e-3 of these tolerances on three BLAS kernels (Haswell, Sandybridge, Nehalem)
    assert Phi.T @ m @ Phi == pytest.approx(np.eye(n - 1), abs=1e-12)
    assert modal.M == pytest.approx(np.eye(n - 1), abs=1e-12)
    assert modal.K == pytest.approx(np.diag(w2), abs=1e-9 * w2.max())
    assert k @ Phi == pytest.approx(m @ Phi * w2, abs=1e-9 * np.abs(k).max() * np.abs(Phi).max())
    # a second method: the eigenvalues of the non-symmetric m^-1 k (general eigensolver); its
    # rounding grows with the spread of the eigenvalues (measured 6e-16 relative)
    assert np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real) == pytest.approx(w2, rel=1e-10)


def test_single_sprung_mass_frequency() -> None:
    modal = sprung_modal_analysis(chain_vehicle(chain(2)))
    assert modal.omega == pytest.approx([math.sqrt(6.3e6 / 8875.0)], rel=1e-14)  # 1 x 1: a few roundings


def test_single_mass_has_no_sprung_modes() -> None:
    modal = sprung_modal_analysis(chain_vehicle(chain(1)))
    assert modal.omega.size == 0 and modal.Phi.shape == (0, 0) and modal.classical


def caughey_asymmetry(veh: LinearVehicle) -> float:
    """||c m^-1 k - k m^-1 c|| / (||c|| ||m^-1|| ||k||) of the sprung part: zero iff classical."""
    m, k, c = veh.M[1:, 1:], veh.K[1:, 1:], veh.C[1:, 1:]
    mi = np.linalg.inv(m)
    return np.abs(c @ mi @ k - k @ mi @ c).max() / (np.abs(c).max() * np.abs(mi).max() * np.abs(k).max())


def test_table1_damping_is_not_classical() -> None:
    """The paper's c1, c2 are not proportional: Phi^T c Phi has an off-diagonal term of
    order the diagonal, and the Caughey–O'Kelly commutator is far from zero."""
    veh = chain_vehicle(chain(3))
    modal = sprung_modal_analysis(veh)
    assert not modal.classical
    off = abs(modal.C[0, 1])
    assert off > 0.1 * np.abs(np.diag(modal.C)).min()
    # Phi^T c Phi by two products: asymmetry ~ n eps |c| |Phi|^2, and every entry is of that order
    # here (the off-diagonal is > 0.1 of the diagonal); measured: exact
    assert modal.C == pytest.approx(modal.C.T, rel=1e-12)
    assert caughey_asymmetry(veh) > 1e-2


@pytest.mark.parametrize("a, b", [(0.5, 1e-3), (0.0, 2e-3), (3.0, 0.0)])
@pytest.mark.parametrize("n", [3, 5])
def test_proportional_damping_is_classical(n: int, a: float, b: float) -> None:
    """C = a M + b K (Rayleigh): classical, with modal damping ratios a/(2w) + b w/2."""
    base = chain_vehicle(chain(n))
    veh = LinearVehicle(M=base.M, C=a * base.M + b * base.K, K=base.K, G=base.G)
    modal = sprung_modal_analysis(veh)
    assert modal.classical
    assert caughey_asymmetry(veh) <= 1e-14
    w = modal.omega
    # from the modal diagonal of a classical C: ~n eps relative (measured 1.5e-15)
    assert modal.damping_ratios == pytest.approx(a / (2.0 * w) + b * w / 2.0, rel=1e-10)


def test_undamped_chain_is_classical() -> None:
    assert sprung_modal_analysis(chain_vehicle(ChainParams(c=(0.0, 0.0)))).classical


# ------------------------------------------------------------------ time response vs solve_ivp
Rail = Callable[[float], float]
T_END = 0.1  # s: ~18 periods of the wheel-on-contact mode (~185 Hz), ~1 of the bogie mode
A_RAIL = 1e-5  # m: 10 um, a tenth of the static Hertz compression: contact never opens
OMEGA_RAIL = 2.0 * math.pi * 20.0  # rad/s


def reference_response(
    veh: LinearVehicle, ct: ContactParams, x0: np.ndarray, v0: np.ndarray,
    u: Rail, du: Rail, ddu: Rail, t: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(x(t), P(t)) of  M x'' + C x' + K x = G - e_w P  by solve_ivp (DOP853, rtol 1e-11).

    Hertz / linear: P = law(x_w - u(t)) in the right-hand side.  Permanent: x_w = u(t) is
    prescribed, the other DOFs are integrated, and P is the wheel row's reaction
    G_w - (M x'' + C x' + K x)_w with x_w'' = u''(t).  The unknowns are the deviations
    y = x - x0 (the same equations; it keeps rtol meaningful when the sprung masses sit
    0.2 m below the origin under gravity 'each').
    """
    n, w = veh.n, veh.wheel
    M, C, K, Gv = veh.M, veh.C, veh.K, veh.G
    if ct.law is ContactLaw.PERMANENT:
        s = [i for i in range(n) if i != w]
        Ms = M[np.ix_(s, s)]

        def full(tt: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            x, v = x0.copy(), np.zeros(n)
            x[s] += y[: n - 1]
            v[s] = y[n - 1 :]
            x[w], v[w] = u(tt), du(tt)
            return x, v

        def accel(tt: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
            f = Gv - K @ x - C @ v
            a = np.empty(n)
            a[w] = ddu(tt)
            a[s] = np.linalg.solve(Ms, f[s] - M[s, w] * a[w])
            return a

        def rhs(tt: float, y: np.ndarray) -> np.ndarray:
            x, v = full(tt, y)
            return np.concatenate([v[s], accel(tt, x, v)[s]])

        y0 = np.concatenate([np.zeros(n - 1), v0[s]])
        # the reference's own error (DOP853 at rtol 1e-11) is far below the Newmark errors it measures
        sol = solve_ivp(rhs, (t[0], t[-1]), y0, method="DOP853", rtol=1e-11, atol=1e-18, t_eval=t)
        assert sol.success
        X, P = np.empty((t.size, n)), np.empty(t.size)
        for j, tt in enumerate(t):
            x, v = full(tt, sol.y[:, j])
            X[j] = x
            P[j] = (Gv - K @ x - C @ v - M @ accel(tt, x, v))[w]
        return X, P

    Minv = np.linalg.inv(M)
    e_w = veh.e_w

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        x, v = x0 + y[:n], y[n:]
        P = contact_force(ct, x[w] - u(tt))
        return np.concatenate([v, Minv @ (Gv - K @ x - C @ v - e_w * P)])

    sol = solve_ivp(rhs, (t[0], t[-1]), np.concatenate([np.zeros(n), v0]), method="DOP853",
                    rtol=1e-11, atol=1e-18, t_eval=t)
    assert sol.success
    X = x0 + sol.y[:n].T
    P = np.array([contact_force(ct, X[j, w] - u(tt)) for j, tt in enumerate(t)])
    return X, P


def newmark_response(
    veh: LinearVehicle, ct: ContactParams, state: VehicleState, u: Rail, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """Displacements and contact forces at t_k = k T/steps, k = 0..steps."""
    stepper = NewmarkStepper(veh, ct)
    h = T_END / steps
    X, P = [state.x], [state.P]
    for k in range(steps):
        t_end = (k + 1) * h
        state = stepper.advance(state, u(t_end), t_end, h)
        X.append(state.x)
        P.append(state.P)
    return np.array(X), np.array(P)


def perturbed(veh: LinearVehicle, st: VehicleState, dx: np.ndarray, dv: np.ndarray, ct: ContactParams) -> VehicleState:
    """``st`` with displacements/velocities perturbed and consistent accelerations."""
    x, v = st.x + dx, st.v + dv
    P = contact_force(ct, x[veh.wheel] - st.u)
    a = np.linalg.solve(veh.M, veh.G - veh.K @ x - veh.C @ v - veh.e_w * P)
    return VehicleState.of(x, v, a, st.u, P)


def zero(t: float) -> float:
    return 0.0


def sine(t: float) -> float:
    return A_RAIL * math.sin(OMEGA_RAIL * t)


def dsine(t: float) -> float:
    return A_RAIL * OMEGA_RAIL * math.cos(OMEGA_RAIL * t)


def ddsine(t: float) -> float:
    return -A_RAIL * OMEGA_RAIL**2 * math.sin(OMEGA_RAIL * t)


#: Permanent contact is linear in u_rail, so any amplitude will do; 1 mm keeps the dynamic
#: part well above the rounding of positions that sit 0.19 m below the origin ('each').
A_BUMP = 1e-3


def bump(t: float) -> float:
    """A (1 - cos W t)^2: u and its first three derivatives vanish at t = 0 (consistent with
    a static start, see the permanent-contact test)."""
    return A_BUMP * (1.0 - math.cos(OMEGA_RAIL * t)) ** 2


def dbump(t: float) -> float:
    W = OMEGA_RAIL
    return A_BUMP * 2.0 * W * (1.0 - math.cos(W * t)) * math.sin(W * t)


def ddbump(t: float) -> float:
    W = OMEGA_RAIL
    return A_BUMP * 2.0 * W * W * (math.sin(W * t) ** 2 + (1.0 - math.cos(W * t)) * math.cos(W * t))


#: name -> (contact law, how to start, u, u', u'')
RESPONSE_CASES = {
    "hertz-free-perturbed": ("hertz", "perturbed", zero, zero, zero),
    "hertz-forced-sine": ("hertz", "static", sine, dsine, ddsine),
    "linear-free-from-rest": ("linear", "rest", zero, zero, zero),
    "linear-forced-sine": ("linear", "static", sine, dsine, ddsine),
    "permanent-forced-bump": ("permanent", "static", bump, dbump, ddbump),
}
#: Step counts over T_END.  h = 100, 50, 25 us resolve the ~1.2e3 rad/s contact mode
#: (w h = 0.12 .. 0.03).  With the wheel on the rail (permanent) the fastest motions are the
#: bogie (59 rad/s) and the input's 2 W = 251 rad/s: h = 400, 200, 100 us, which keeps the
#: truncation error far above the rounding floor of absolute positions (~eps |x| / h^2 in
#: the accelerations).
STEPS = {"hertz": (1000, 2000, 4000), "linear": (1000, 2000, 4000), "permanent": (250, 500, 1000)}


def highest_frequency(veh: LinearVehicle, ct: ContactParams) -> float:
    """Largest undamped natural frequency [rad/s] with the contact linearised (k_H at the
    static load) or the wheel fixed (permanent)."""
    K = veh.K.copy()
    if ct.law is ContactLaw.PERMANENT:
        keep = list(range(1, veh.n))
        return math.sqrt(np.linalg.eigvals(np.linalg.solve(veh.M[np.ix_(keep, keep)],
                                                           K[np.ix_(keep, keep)])).real.max())
    k_lin = ct.k_c if ct.law is ContactLaw.LINEAR else 1.5 * ct.C_H ** (2 / 3) * veh.total_load ** (1 / 3)
    K[veh.wheel, veh.wheel] += k_lin
    return math.sqrt(np.linalg.eigvals(np.linalg.solve(veh.M, K)).real.max())


@pytest.fixture(scope="module")
def responses() -> dict[tuple[str, str], dict]:
    """Newmark at three step sizes and the reference on the finest grid, per case."""
    out = {}
    for gravity in ("wheel", "each"):
        veh = chain_vehicle(chain(3, gravity))
        for name, (law, start, u, du, ddu) in RESPONSE_CASES.items():
            ct = ContactParams(law=law)
            if start == "perturbed":  # release from static with the bogie and body displaced/moving
                st0 = perturbed(veh, static_state(veh, ct, 0.0), np.array([0.0, 2e-4, -1e-3]),
                                np.array([0.0, 1e-2, 0.0]), ct)
            else:
                st0 = initial_state(veh, ct, InitialState(start), u(0.0))
            steps = STEPS[law]
            t = np.linspace(0.0, T_END, steps[-1] + 1)
            X_ref, P_ref = reference_response(veh, ct, st0.x.copy(), st0.v.copy(), u, du, ddu, t)
            runs = {n: newmark_response(veh, ct, st0, u, n) for n in steps}
            out[(gravity, name)] = dict(veh=veh, ct=ct, X_ref=X_ref, P_ref=P_ref, runs=runs, u=u, steps=steps)
    return out


def errors(case: dict, steps: int) -> tuple[float, float]:
    """Max error of x (all DOFs) and P over the run, relative to the dynamic range of each."""
    stride = case["steps"][-1] // steps
    X_ref, P_ref = case["X_ref"][::stride], case["P_ref"][::stride]
    X, P = case["runs"][steps]
    ex = np.abs(X - X_ref).max() / np.abs(case["X_ref"] - case["X_ref"][0]).max()
    eP = np.abs(P - P_ref).max() / np.abs(case["P_ref"] - case["P_ref"][0]).max()
    return float(ex), float(eP)


CASE_IDS = [(g, n) for g in ("wheel", "each") for n in RESPONSE_CASES]


@pytest.mark.parametrize("gravity, name", CASE_IDS)
def test_newmark_matches_solve_ivp_within_a_priori_bound(responses, gravity: str, name: str) -> None:
    """At the finest step the error is below the trapezoidal rule's phase error after T of
    the highest linearised mode, w^3 h^2 T / 12: ~1e-2 at h = 25 us for the ~1.2e3 rad/s
    wheel-on-contact mode; ~2e-5 at h = 100 us for the 59 rad/s bogie mode of the
    permanent case.  The reference's own error (rtol 1e-11) is negligible against it."""
    case = responses[(gravity, name)]
    h = T_END / case["steps"][-1]
    w = highest_frequency(case["veh"], case["ct"])
    bound = w**3 * h * h * T_END / 12.0
    ex, eP = errors(case, case["steps"][-1])
    assert ex <= bound
    if case["ct"].law is not ContactLaw.PERMANENT:
        assert eP <= bound
    assert 1e-6 < bound < 2e-2


@pytest.mark.parametrize("gravity, name", CASE_IDS)
def test_newmark_error_is_second_order(responses, gravity: str, name: str) -> None:
    """Halving h divides the error by ~4 (3.6..4.4 leaves room for the pre-asymptotic part at
    h = 100 us, where w h ~ 0.12 for the contact mode)."""
    case = responses[(gravity, name)]
    e = [errors(case, s) for s in case["steps"]]
    for (ex1, eP1), (ex2, eP2) in zip(e, e[1:]):
        assert 3.6 <= ex1 / ex2 <= 4.4
        assert 3.6 <= eP1 / eP2 <= 4.4


@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_permanent_contact_wheel_follows_rail_and_reaction_converges(responses, gravity: str) -> None:
    """Permanent contact is a constraint (an index-3 DAE when u_rail is prescribed): the
    wheel sits exactly on u_rail at every step, and P, the constraint reaction, converges
    to the reference reaction.  The trapezoidal rule recovers the wheel's acceleration by
    differencing its prescribed positions, which leaves an alternating (-1)^k part in P
    whose size depends on how consistent the start is: this input has u = u' = u'' = u''' = 0
    at t = 0, matching the static start."""
    case = responses[(gravity, "permanent-forced-bump")]
    for steps in case["steps"]:
        X, _ = case["runs"][steps]
        t = np.arange(steps + 1) * (T_END / steps)
        assert X[1:, 0] == pytest.approx([case["u"](tt) for tt in t[1:]], rel=4 * EPS, abs=1e-18)
    # P carries the input's 2 W = 251 rad/s: (2 W)^3 h^2 T / 12 ~ 1.3e-4 at h = 100 us
    assert errors(case, case["steps"][-1])[1] <= 1e-3


@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_forced_cases_stay_in_contact_and_are_nontrivial(responses, gravity: str) -> None:
    """Preconditions of the comparison: Hertz contact stays closed (the law is smooth
    there), the response is dynamic, and the damping is the non-classical Table 1 set."""
    for name in RESPONSE_CASES:
        case = responses[(gravity, name)]
        if case["ct"].law is ContactLaw.HERTZ:
            assert case["P_ref"].min() > 0.5 * case["veh"].total_load
        assert np.abs(case["X_ref"] - case["X_ref"][0]).max() > 1e-6
        assert not sprung_modal_analysis(case["veh"]).classical


def test_gravity_conventions_differ_in_sprung_positions_not_in_static_force(responses) -> None:
    """Same static contact force, sprung masses in different places (note 'The vehicle')."""
    wheel = responses[("wheel", "hertz-forced-sine")]
    each = responses[("each", "hertz-forced-sine")]
    # the total load, through two different static solves (measured 4e-14 relative)
    assert wheel["P_ref"][0] == pytest.approx(each["P_ref"][0], rel=1e-12)
    assert each["X_ref"][0, 2] - wheel["X_ref"][0, 2] > 0.1  # body 0.17 m lower under its weight


# ------------------------------------------------------------------ implicit contact solve
def hertz_root_decimal(C_H: float, d: float, s: float) -> float:
    """P solving P = C_H (d - s P)^(3/2), with y = sqrt(d - s P): (s C_H) y^3 + y^2 = d,
    by Newton in 60-digit decimal arithmetic from the upper bound sqrt(d)."""
    with localcontext() as ctx:
        ctx.prec = 60
        a, dd = Decimal(s) * Decimal(C_H), Decimal(d)
        y = min(dd.sqrt(), (dd / a) ** (Decimal(1) / Decimal(3)))
        for _ in range(200):
            step = ((a * y + 1) * y * y - dd) / (y * (3 * a * y + 2))
            y -= step
            if abs(step) <= Decimal(10) ** -50 * y:
                break
        return float(Decimal(C_H) * y * y * y)


D_VALUES = [10.0**e for e in range(-12, 0)]  # 1 pm .. 0.1 m
S_VALUES = [10.0**e for e in range(-16, -3)]  # wheel compliances h^2/(4 m) and wider


@pytest.mark.parametrize("s", S_VALUES)
def test_hertz_implicit_solve_to_machine_precision(s: float) -> None:
    """Over 12 decades of d and 13 of s: within 8 ulps of the exact root, and the
    residual P - C_H (d - s P)^(3/2) is at rounding level, measured against the
    conditioning 1.5 C_H sqrt(xi) (d + s P) of evaluating the law at xi = d - s P."""
    ct = ContactParams(law="hertz", C_H=C_H_T1)
    for d in D_VALUES:
        P = solve_implicit_contact(ct, d, s)
        exact = hertz_root_decimal(C_H_T1, d, s)
        assert abs(P - exact) <= 8 * EPS * exact
        xi = d - s * P
        assert xi > 0.0 and P <= d / s
        residual = abs(P - C_H_T1 * xi**1.5)
        assert residual <= 8 * EPS * (P + 1.5 * C_H_T1 * math.sqrt(xi) * (d + s * P))


@pytest.mark.parametrize("d", [0.0, -1e-15, -1e-6, -1.0])
def test_hertz_zero_force_in_tension(d: float) -> None:
    ct = ContactParams(law="hertz")
    for s in (1e-14, 1e-9):
        assert solve_implicit_contact(ct, d, s) == 0.0
    assert contact_force(ct, d) == 0.0


@pytest.mark.parametrize("d", [-1e-4, -1e-9, 1e-9, 1e-4])
@pytest.mark.parametrize("s", [1e-14, 1e-10, 1e-6])
def test_linear_and_permanent_implicit_solve(d: float, s: float) -> None:
    lin = ContactParams(law="linear", k_c=1.5e9)
    P = solve_implicit_contact(lin, d, s)
    # residual at rounding level of evaluating k_c (d - s P) (cancellation when k_c s >> 1)
    assert abs(P - lin.k_c * (d - s * P)) <= 4 * EPS * lin.k_c * (abs(d) + s * abs(P))
    assert P == pytest.approx(lin.k_c * d / (1.0 + lin.k_c * s), rel=2 * EPS)
    assert math.copysign(1.0, P) == math.copysign(1.0, d)
    perm = ContactParams(law="permanent")
    P = solve_implicit_contact(perm, d, s)
    assert P == d / s
    assert abs(d - s * P) <= 2 * EPS * abs(d)  # no compression: the wheel is on the rail


def test_contact_force_laws() -> None:
    hertz, lin, perm = (ContactParams(law=x) for x in ("hertz", "linear", "permanent"))
    xi = 1e-4
    assert contact_force(hertz, xi) == pytest.approx(C_H_T1 * xi**1.5, rel=4 * EPS)
    assert contact_force(lin, xi) == 1.5e9 * xi
    assert contact_force(lin, -xi) == -1.5e9 * xi
    with pytest.raises(ValueError, match="permanent contact has no force law"):
        contact_force(perm, xi)


def test_static_compression_table1() -> None:
    """(P0/C_H)^(2/3) ~ 0.1 mm, inverse of the law; the default k_c is the linearised Hertz
    stiffness 1.5 C_H^(2/3) P0^(1/3) ~ 1.48e9 N/m (2%: the default is rounded to 1.5e9)."""
    hertz = ContactParams()
    P0 = sum(M_T1) * G
    xi = static_compression(hertz, P0)
    assert xi == pytest.approx(9.94e-5, rel=1e-3)
    assert contact_force(hertz, xi) == pytest.approx(P0, rel=1e-14)  # two pow roundings (measured 7e-16)
    k_H = 1.5 * C_H_T1 ** (2 / 3) * P0 ** (1 / 3)
    assert ContactParams().k_c == pytest.approx(k_H, rel=2e-2)
    dxi = 1e-9 * xi
    slope = (contact_force(hertz, xi + dxi) - contact_force(hertz, xi - dxi)) / (2 * dxi)
    assert slope == pytest.approx(k_H, rel=1e-6)
    assert static_compression(ContactParams(law="linear"), P0) == P0 / 1.5e9
    assert static_compression(ContactParams(law="permanent"), P0) == 0.0


# ------------------------------------------------------------------ initial states
LAWS = ["hertz", "linear", "permanent"]


@pytest.mark.parametrize("u0", [0.0, -1e-5, 1e-5])
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_rest_state(gravity: str, law: str, u0: float) -> None:
    """Zero deflections and velocities; P from the initial compression -u0 (permanent: the
    wheel on the rail at u0, P = 0); accelerations M^-1 (G - K x - e_w P), i.e.
    M^-1 (G - e_w P) whenever x = 0: the load applied suddenly."""
    veh = chain_vehicle(chain(3, gravity))
    ct = ContactParams(law=law)
    st = rest_state(veh, ct, u0)
    assert st is not None and st.u == u0
    x_exp = np.zeros(3)
    if law == "permanent":
        x_exp[0] = u0
        P = 0.0
    elif law == "hertz":
        P = C_H_T1 * (-u0) ** 1.5 if u0 < 0 else 0.0
    else:
        P = 1.5e9 * (-u0)
    assert np.array_equal(st.x, x_exp) and np.array_equal(st.v, np.zeros(3))
    # closed forms of a few operations (measured: exact)
    assert st.P == pytest.approx(P, rel=1e-14, abs=0.0)
    a_exp = (veh.G - veh.K @ x_exp - np.array([P, 0.0, 0.0])) / np.array(M_T1)
    assert st.a == pytest.approx(a_exp, rel=1e-14, abs=1e-14)
    if u0 == 0.0 and gravity == "wheel":  # the paper's start: only the wheel accelerates, at P0/m1
        assert st.a == pytest.approx([sum(M_T1) * G / M_T1[0], 0.0, 0.0], rel=1e-14)
    assert initial_state(veh, ct, InitialState.REST, u0).X.tolist() == st.X.tolist()


@pytest.mark.parametrize("u0", [0.0, 2e-3])
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_static_state(gravity: str, law: str, u0: float) -> None:
    """K x = G - e_w P with P the total load, the wheel (P/C_H)^(2/3) (Hertz) or P/k_c
    (linear) below the rail at u0, and the sprung masses in closed form: in the paper's
    convention the sprung springs carry nothing (all at the wheel's position); with
    'each', spring i carries the weight above it, g sum_{j>i} m_j."""
    veh = chain_vehicle(chain(3, gravity))
    ct = ContactParams(law=law)
    st = static_state(veh, ct, u0)
    P0 = sum(M_T1) * G
    # from the inverse of the augmented (n+1) x (n+1) system: P (measured: exact), the residual
    # ~ n eps |K| |x| (|K| |x| <= 13 P0) and the positions' rounding relative to the largest one
    assert st.P == pytest.approx(P0, rel=1e-13)
    assert veh.K @ st.x == pytest.approx(veh.G - veh.e_w * st.P, abs=1e-9 * P0)
    comp = {"hertz": (P0 / C_H_T1) ** (2 / 3), "linear": P0 / 1.5e9, "permanent": 0.0}[law]
    # abs: rounding of the augmented solve, relative to the largest position (0.19 m for 'each')
    assert st.x[0] == pytest.approx(u0 + comp, rel=1e-12, abs=10 * EPS * np.abs(st.x).max())
    if gravity == "wheel":
        assert st.x[1:] == pytest.approx([st.x[0]] * 2, rel=1e-12)
    else:
        x1 = st.x[0] + G * (M_T1[1] + M_T1[2]) / K_T1[0]
        x2 = x1 + G * M_T1[2] / K_T1[1]
        assert st.x[1:] == pytest.approx([x1, x2], rel=1e-12, abs=0)  # measured 2.2e-16
    assert np.all(st.v == 0.0) and np.all(st.a == 0.0) and st.u == u0
    assert initial_state(veh, ct, InitialState.STATIC, u0).X.tolist() == st.X.tolist()


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("gravity", ["wheel", "each"])
def test_static_state_is_a_fixed_point_of_newmark(gravity: str, law: str) -> None:
    veh = chain_vehicle(chain(3, gravity))
    ct = ContactParams(law=law)
    st0 = static_state(veh, ct, 1e-3)
    stepper = NewmarkStepper(veh, ct)
    st = st0
    h, steps = 1e-4, 20
    for k in range(steps):
        st = stepper.advance(st, 1e-3, (k + 1) * h, h)
    # 20 steps of a state at rest: rounding ~ steps eps max|x| absolute (measured 9e-15 m), which
    # pytest's default abs, 1e-12 m, covers for the wheel's 0.1 mm; rel for the larger positions
    assert st.x == pytest.approx(st0.x, rel=1e-12, abs=1e-12)
    # The tolerance on P follows from the conditioning, not from one machine's rounding.
    # Permanent contact: P = d/s, with s = [K + 2C/h + 4M/h^2]^-1_ww the wheel's compliance
    # over a step (~2e-12 m/N).  The prediction d sums terms as large as the absolute
    # positions |x| (0.19 m for "each"), with a rounding of ~eps |x| per term (3n of them,
    # positions, and velocities and accelerations, which are difference quotients of
    # positions); each step adds such an error, so after `steps` steps
    # |dP| <= steps * 3n * eps * max|x| / s (2e-3 N here, 2e-8 of P0).  SkylakeX's BLAS
    # kernel gave 2.3e-4 N, Zen's 4e-5 N.  The compliant laws divide by s + 1/k, far less.
    n = veh.n
    s = np.linalg.inv(veh.K + (2.0 / h) * veh.C + (4.0 / h**2) * veh.M)[veh.wheel, veh.wheel]
    tol = steps * 3 * n * np.finfo(float).eps * np.abs(st0.x).max() / s
    assert abs(st.P - st0.P) <= tol, (st.P - st0.P, tol)
    # v and a are difference quotients of absolute positions (up to 0.19 m for 'each'):
    # rounding ~eps |x| / h ~ 4e-13 m/s and eps |x| / h^2 ~ 4e-9 m/s^2 per step
    assert np.abs(st.v).max() <= 1e-10
    assert np.abs(st.a).max() <= 1e-6


def test_static_state_of_general_vehicle_with_wheel_not_first() -> None:
    """A two-mass vehicle given by its matrices, wheel DOF last: the contact still carries
    the total load and K x = G - e_w P."""
    M = np.diag([500.0, 100.0])
    K = np.array([[2e6, -2e6], [-2e6, 2e6]])
    veh = LinearVehicle(M=M, C=np.zeros((2, 2)), K=K, G=[500.0 * G, 100.0 * G], wheel=1)
    st = static_state(veh, ContactParams(), 0.0)
    # a 3 x 3 augmented inverse: a few roundings (measured: exact)
    assert st.P == pytest.approx(600.0 * G, rel=1e-13)
    assert st.x[1] == pytest.approx((600.0 * G / C_H_T1) ** (2 / 3), rel=1e-12)
    assert st.x[0] - st.x[1] == pytest.approx(500.0 * G / 2e6, rel=1e-10)


def test_static_state_refuses_unsupported_vehicles() -> None:
    """A DOF with no spring path to the wheel, or a net upward load, has no static contact."""
    M = np.eye(2)
    floating = LinearVehicle(M=M, C=np.zeros((2, 2)), K=np.zeros((2, 2)), G=[1.0, 1.0])
    with pytest.raises(ValueError, match="no static equilibrium"):
        static_state(floating, ContactParams(), 0.0)
    lifted = LinearVehicle(M=M, C=np.zeros((2, 2)), K=np.array([[1.0, -1.0], [-1.0, 1.0]]), G=[-1.0, -1.0])
    with pytest.raises(ValueError, match="no static contact"):
        static_state(lifted, ContactParams(), 0.0)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), "heavy"])
@pytest.mark.parametrize("index", [0, 2])
def test_bad_mass(index: int, value: object) -> None:
    m = list(M_T1)
    m[index] = value
    with pytest.raises(ValueError, match=rf"`m\[{index + 1}\]` must be .*> 0 kg, got"):
        ChainParams(m=tuple(m))


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
@pytest.mark.parametrize("index", [0, 1])
def test_bad_stiffness(index: int, value: float) -> None:
    k = list(K_T1)
    k[index] = value
    with pytest.raises(ValueError, match=rf"`k\[{index + 1}\]` must be .*> 0 N/m, got"):
        ChainParams(k=tuple(k))


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("-inf")])
def test_bad_dashpot(value: float) -> None:
    with pytest.raises(ValueError, match=r"`c\[2\]` must be .*>= 0 N\.s/m, got"):
        ChainParams(c=(23e3, value))
    assert ChainParams(c=(0.0, 0.0)).c == (0.0, 0.0)


@pytest.mark.parametrize(
    "k, c", [((6.3e6,), C_T1), (K_T1, (23e3,)), ((6.3e6, 1.0, 2.0), (1.0, 2.0, 3.0)), ((), ())]
)
def test_wrong_list_lengths(k: tuple, c: tuple) -> None:
    with pytest.raises(ValueError, match=r"`k` and `c` must hold N-1 = 2 values for N = 3 masses"):
        ChainParams(m=M_T1, k=k, c=c)


def test_no_masses() -> None:
    with pytest.raises(ValueError, match=r"`m` must hold at least one mass"):
        ChainParams(m=(), k=(), c=())


@pytest.mark.parametrize("value", [0.0, -9.81, float("nan")])
def test_bad_gravity_acceleration(value: float) -> None:
    with pytest.raises(ValueError, match=r"`g` must be .*> 0 m/s\^2"):
        ChainParams(g=value)


@pytest.mark.parametrize("name, unit", [("C_H", r"N/m\^1\.5"), ("k_c", "N/m")])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_bad_contact_constants(name: str, unit: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"`{name}` must be .*> 0 {unit}"):
        ContactParams(**{name: value})


def test_unknown_contact_law() -> None:
    with pytest.raises(ValueError, match=r'`law` must be one of "permanent" \| "linear" \| "hertz", got \'elastic\''):
        ContactParams(law="elastic")


def test_unknown_gravity_convention() -> None:
    with pytest.raises(ValueError, match=r'`gravity` must be one of "wheel" \| "each", got \'moon\''):
        ChainParams(gravity="moon")


def test_unknown_initial_state() -> None:
    pattern = r'`initial` must be one of "rest" \| "static", got \'sometimes\''
    with pytest.raises(ValueError, match=pattern):
        parse_enum(InitialState, "initial", "sometimes")
    veh = chain_vehicle(ChainParams())
    with pytest.raises(ValueError, match=pattern):
        VehicleSetup(veh, ContactParams(), "sometimes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=pattern):
        initial_state(veh, ContactParams(), "sometimes")  # type: ignore[arg-type]


def test_initial_state_given_as_string_is_honoured() -> None:
    """Strings are parsed like the Enums (regression: "static" used to give the rest state)."""
    veh = chain_vehicle(ChainParams())
    ct = ContactParams()
    assert VehicleSetup(veh, ct, "static").initial is InitialState.STATIC  # type: ignore[arg-type]
    st = initial_state(veh, ct, "static")  # type: ignore[arg-type]
    assert st.P == pytest.approx(veh.total_load, rel=1e-13)  # as in test_static_state


def test_enum_members_are_accepted() -> None:
    assert ContactParams(law=ContactLaw.LINEAR).law is ContactLaw.LINEAR
    assert ChainParams(gravity=Gravity.EACH).gravity is Gravity.EACH


ZERO3 = np.zeros((3, 3))
GOOD_M = np.diag(M_T1)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"M": [[1.0, 0.1], [0.0, 1.0]]}, r"`M` must be symmetric"),
        ({"M": np.diag([1.0, -1.0])}, r"`M` must be positive definite"),
        ({"M": np.diag([1.0, 0.0])}, r"`M` must be positive definite"),
        ({"M": [[1.0, 2.0], [2.0, 1.0]]}, r"`M` must be positive definite"),
        ({"M": [[1.0, float("nan")], [float("nan"), 1.0]]}, r"`M` must hold finite values"),
        ({"M": np.ones((2, 3))}, r"`M` must be a square matrix"),
        ({"K": np.diag([1.0, -1.0])}, r"`K` must be positive semi-definite"),
        ({"K": [[0.0, 1.0], [0.0, 0.0]]}, r"`K` must be symmetric"),
        ({"C": np.diag([-1.0, 0.0])}, r"`C` must be positive semi-definite"),
        ({"C": np.zeros((3, 3))}, r"`C` must be a 2x2 matrix"),
        ({"G": [1.0]}, r"`G` must hold 2 finite static loads"),
        ({"G": [1.0, float("inf")]}, r"`G` must hold 2 finite static loads"),
        ({"wheel": 2}, r"`wheel` must be an index in 0\.\.1"),
        ({"wheel": -1}, r"`wheel` must be an index in 0\.\.1"),
    ],
)
def test_bad_linear_vehicle(kwargs: dict, pattern: str) -> None:
    base = dict(M=np.eye(2), C=np.zeros((2, 2)), K=np.array([[1.0, -1.0], [-1.0, 1.0]]), G=[1.0, 1.0], wheel=0)
    with pytest.raises(ValueError, match=pattern):
        LinearVehicle(**(base | kwargs))


@pytest.mark.parametrize("h", [0.0, -1e-4])
def test_bad_step(h: float) -> None:
    veh = chain_vehicle(ChainParams())
    ct = ContactParams()
    with pytest.raises(ValueError, match=r"`h` must be > 0 s"):
        NewmarkStepper(veh, ct).advance(rest_state(veh, ct, 0.0), 0.0, 1.0, h)
