"""Several wheels in-process (issue 12): the bogie's bounce equivalence, static reactions, the
coupled runs against single-wheel runs, the offset receptance by quadrature, and the dynamic
several-contact built-ins against the long finite beam of tests/reference/finite_beam_multi.py.

Tolerances: the coupling converges every step to rtol = 1e-10 (and atol_P = 1e-6 N), so two runs
that solve the same equations agree to ~1e-9 P0; differences of physics or discretisation are
stated where they are measured.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st

import wheelrail
from wheelrail import errors as wheelrail_errors
from wheelrail.cli import main as wheelrail_main
from track_model.offset_receptance import alpha_offset_quadrature
from vehicle_model.contact import (
    ContactParams,
    solve_implicit_contact,
    solve_implicit_contacts,
)
from vehicle_model.linear import chain_vehicle
from vehicle_model.newmark import NewmarkStepper, initial_state
from vehicle_model.params import ChainParams, Gravity
from wheelrail.io.results import contact_loss_intervals
from wheelrail.io.scenario_files import load_vehicle_toml, replaced
from wheelrail.model.vehicle_file import VEHICLES_DIR

from reference.finite_beam_multi import reference_run, two_chains

P0 = 98100.0  # N: (1125 + 2000 + 6875) kg x 9.81, the paper's static wheel load
#: Two runs of the same equations converge each step to rtol = 1e-10; their difference is a
#: few convergence tolerances, far below this.
SAME = 1e-8


def _run(name: str, **changes):
    return wheelrail.run_scenario(replaced(wheelrail.builtin(name), **changes), backend="direct").result


def _vehicle_copy(tmp_path: Path, shipped: str, **changes) -> str:
    """A copy of a shipped vehicle file with some keys changed (e.g. the positions)."""
    data = tomllib.loads((VEHICLES_DIR / shipped).read_text())
    data.update(changes)

    def value(v):
        return json.dumps(v) if not isinstance(v, dict) else None

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, entries in ((k, v) for k, v in data.items() if isinstance(v, dict)):
        lines.append(f"[{table}]")
        lines += [f"{k} = {value(v)}" for k, v in entries.items()]
    path = tmp_path / f"{Path(shipped).stem}-{len(list(tmp_path.iterdir()))}.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


# ------------------------------------------------------------------------------------------
# the vehicles alone
# ------------------------------------------------------------------------------------------
def test_bogie_in_pure_bounce_is_two_table1_chains() -> None:
    """Both wheelsets driven by the same rail input: the bogie's wheels, frame and body move like
    the damped Table-1 chain's m1, m2 and m3 (m_b = 2 m2, m_c = 2 m3, k_s = 2 k2, c_s = 2 c2),
    the frame does not pitch, and each wheel's Hertz force is the chain's.  The two systems are
    the same equations in other coordinates, so they differ by rounding only: cond(K_eff) = 12
    per step, accumulated over 4000 steps and through the stiff Hertz law (the input, a 7 Hz
    swell near the bogie's 9.2 Hz bounce, makes the wheels nearly lift off): measured 3e-10 of
    the displacements and 5e-11 P0; tolerance 1e-8."""
    spec = load_vehicle_toml("bogie.toml")
    bogie, chain = spec.linear_vehicle(), chain_vehicle(ChainParams())
    contact = ContactParams("hertz", 98.92e9)
    h, n = 8e-5, 4000
    sb, sc = initial_state(bogie, contact, "static"), initial_state(chain, contact, "static")
    step_b, step_c = NewmarkStepper(bogie, contact), NewmarkStepper(chain, contact)
    x_scale, P_range, worst = 0.0, [np.inf, 0.0], np.zeros(4)
    for k in range(1, n + 1):
        t = k * h  # a wavy rail under both wheels: a 100 Hz ripple and a 7 Hz swell
        u = 2e-5 * np.sin(2 * np.pi * 100 * t) + 2e-3 * np.sin(2 * np.pi * 7 * t)
        sb, sc = step_b.advance(sb, (u, u), t, h), step_c.advance(sc, u, t, h)
        x_scale = max(x_scale, float(np.abs(sc.x).max()))
        P_range = [min(P_range[0], sc.P), max(P_range[1], sc.P)]
        xb, xc = sb.x, sc.x
        worst = np.maximum(worst, [
            max(abs(xb[3] - xc[0]), abs(xb[4] - xc[0])),  # wheelsets vs m1
            max(abs(xb[1] - xc[1]), abs(xb[0] - xc[2])),  # frame vs m2, body vs m3
            1.25 * abs(xb[2]),  # pitch at the axle: zero
            max(abs(p - sc.P) for p in sb.P) / P0,
        ])
    assert P_range[0] < 0.2 * P0 and P_range[1] > 2 * P0  # a demanding input
    assert np.all(worst[:3] <= 1e-8 * x_scale), worst
    assert worst[3] <= 1e-8, worst


@pytest.mark.parametrize("name", ["bogie.toml", "car.toml", "two_chains.toml"])
def test_paper_gravity_puts_98_1_kN_at_every_wheel(name: str) -> None:
    """gravity = "wheel": each wheel carries its static reaction under the vehicle's own weight,
    98.1 kN for each of these symmetric vehicles; a static start holds it exactly."""
    spec = load_vehicle_toml(name)
    veh = spec.linear_vehicle()
    assert veh.G[list(veh.wheels)] == pytest.approx([P0] * spec.n_contacts, rel=1e-12)
    assert veh.total_load == pytest.approx(P0 * spec.n_contacts, rel=1e-12)
    state = initial_state(veh, spec.contact, "static")
    assert np.asarray(state.P) == pytest.approx([P0] * spec.n_contacts, rel=1e-9)


def test_gravity_each_on_the_bogie() -> None:
    """gravity = "each": every mass its own weight (the pitch none); the static start's wheel
    forces sum to the total weight and are equal by symmetry."""
    spec = dataclasses.replace(load_vehicle_toml("bogie.toml"), gravity=Gravity.EACH)
    veh = spec.linear_vehicle()
    assert veh.G == pytest.approx(np.array([13750, 4000, 0, 1125, 1125]) * 9.81)
    P = np.asarray(initial_state(veh, spec.contact, "static").P)
    assert P == pytest.approx([P0, P0], rel=1e-9)


# ------------------------------------------------------------------------------------------
# coupled runs against independent results
# ------------------------------------------------------------------------------------------
def test_two_wheels_200_m_apart_reproduce_the_single_wheel_run(tmp_path: Path) -> None:
    """Quasi-static track: alpha(0; v, +-200 m) ~ e^{-0.64 x 200} alpha(0) vanishes, so the
    leading chain over the corrugation runs exactly as the single chain of Fig. 8c does, and the
    trailing one (still 180 m short of the corrugation at 0.3 s) as a single chain on a smooth
    rail: agreement to the convergence tolerance."""
    far = _vehicle_copy(tmp_path, "two_chains.toml", positions=[0.0, 200.0])
    two = _run("two-wheel-fig8c", vehicle_file=far, tend=0.3, x_obs=[])
    lead = _run("paper-fig8c", tend=0.3)
    smooth = _run("paper-fig8c", tend=0.3, irregularity="none")
    for row, single in ((0, lead), (1, smooth)):
        assert np.max(np.abs(two.P[row] - single.P)) <= SAME * P0
        assert np.max(np.abs(two.w0[row] - single.w0)) <= SAME * np.abs(single.w0).max()
    assert lead.P.max() > 1.3 * P0  # the case is not trivial: the start transient and the corrugation


def test_far_wheels_on_the_dynamic_track(tmp_path: Path, capsys) -> None:
    """200 m apart on the dynamic track: the couplings are not small (sup|alpha(Omega; v, -200 m)|
    = 1.33e-2 alpha(0): waves just above the radiation threshold carry far on the lightly damped
    track) and would need ~1000 pole pairs at the default coupling_tol = 1e-4, so the run is
    refused before any fit, naming the key and the size; at coupling_tol = 0.014 both couplings
    are dropped (error bound 1.4e-2 w_static per wheel load; the finite beam's true cross effect
    is 2.7e-3 P0, tests/test_finite_beam_multi.py) and each wheel runs as a single wheel does."""
    far = _vehicle_copy(tmp_path, "two_chains.toml", positions=[0.0, 200.0])
    scenario = tmp_path / "far.toml"
    scenario.write_text(f'scenario = "two-wheel-fig8c-dynamic"\nvehicle_file = "{far}"\nx_obs = []\ntend = 0.3\n')
    assert wheelrail_main(["run", str(scenario), "--backend", "direct", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`coupling_tol`" in err[0] and "0.0133 alpha(0)" in err[0]
    two = _run("two-wheel-fig8c-dynamic", vehicle_file=far, tend=0.3, x_obs=[], coupling_tol=0.014)
    step = wheelrail.builtin("two-wheel-fig8c-dynamic").run.step  # the single wheels on the same grid
    lead = _run("paper-fig8c-dynamic", tend=0.3, step=step)
    smooth = _run("paper-fig8c-dynamic", tend=0.3, irregularity="none", step=step)
    for row, single in ((0, lead), (1, smooth)):
        assert np.max(np.abs(two.P[row] - single.P)) <= SAME * P0


@pytest.mark.parametrize("value", [0.0, -1e-3, 0.1, float("nan")])
def test_coupling_tol_is_checked(value: float) -> None:
    with pytest.raises(wheelrail_errors.ScenarioError, match=r"`coupling_tol` must be in \(0, 0.1\)"):
        wheelrail.builtin("bogie-fig8c-dynamic").replace(coupling_tol=value)


def test_steady_deflections_follow_the_offset_receptance_by_quadrature() -> None:
    """Static start on a smooth rail, quasi-static track: each wheel carries P0 and the rail
    under wheel i deflects by sum_j alpha(0; v, xi_i - xi_j) P0, here evaluated by direct
    quadrature (no code shared with the residues the track uses).  The trailing wheel deflects
    more than the leading one: alpha(-a) > alpha(a) for v > 0 (the bowl lags the load).
    Quadrature to epsrel 1e-11; tolerance 1e-8."""
    r = _run("two-wheel-fig8c", irregularity="none", initial="static", tend=0.01, x_obs=[])
    s = wheelrail.builtin("two-wheel-fig8c")
    p = s.track.params
    a0, ahead, behind = (alpha_offset_quadrature(p, 100.0, xi).real for xi in (0.0, 2.5, -2.5))
    assert r.P[:, -1] == pytest.approx([P0, P0], rel=1e-9)
    assert r.w0[:, -1] == pytest.approx([P0 * (a0 + ahead), P0 * (a0 + behind)], rel=1e-8)
    assert behind > ahead
    assert r.w0[1, -1] - r.w0[0, -1] == pytest.approx(P0 * (behind - ahead), rel=1e-6)


def test_quasi_static_gauge_is_the_superposed_deflection_lines() -> None:
    """On the quasi-static track the gauge is sum_j alpha(0; v, x_obs - x_j(t)) P_j(t); when
    wheel i is over it, that is the rail under wheel i (the track's own u_i = A P), to the
    rounding of the offset sums.  (A step of 1e-4 s puts both passages on communication points.)"""
    s = wheelrail.builtin("two-wheel-fig8c").replace(tend=0.35, step=1e-4)
    r = wheelrail.run_scenario(s, backend="direct").result
    from wheelrail.io.gauges import gauges

    g = gauges(s, r)
    for i, a in enumerate(s.trailing):
        k = int(round((30.0 + a) / s.track.v / s.run.step))  # a communication point: exactly over the gauge
        assert r.t[k] * s.track.v - a == pytest.approx(30.0, abs=1e-9)
        assert g.w[0, k] == pytest.approx(r.w0[i, k], rel=1e-9)


def test_loss_of_contact_at_one_wheel_while_the_other_keeps_it(tmp_path: Path) -> None:
    """A 2 mm dip 0.5 m long on the dynamic track: each wheel flies off and lands, the second
    a_2/v = 25 ms after the first, so for a while one wheel is off the rail while the other is
    on it.  Every step converges (no flagged step, at most 10 iterations), the Hertz law
    holds at each wheel, and the flights cost few iterations: the mean stays within 1.3x the
    same run's on a smooth rail (measured 2.59 against 2.06 with the linear predictor of
    several contacts, which follows the 789 Hz mode trapped between the two wheels and so
    helps the smooth run more than the dip's impacts; 3.35 against 3.01 with the quadratic
    extrapolation alone).

    Against the long finite beam (dt = 2.5e-5 s; 1.25e-5 s moves its flights by < 1e-5 s and
    its impact peaks by 0.3 %): the same flights, their ends within 1.5 steps (measured 0.4-1),
    the impact peaks within 2 % (measured 0.5-0.7 %: the peak of a 3 P0 impact sampled at
    8e-5 s), the impulse of the force over the dip within 1e-3 (measured 2e-4)."""
    x = np.linspace(19.0, 22.0, 601)
    z = np.where((x > 20.0) & (x < 20.5), -2e-3 * np.sin(np.pi * (x - 20.0) / 0.5) ** 2, 0.0)
    profile = tmp_path / "dip.csv"
    np.savetxt(profile, np.column_stack([x, z]), delimiter=",", header="x,z", comments="")
    kw = dict(irregularity="profile", profile_file=str(profile), tend=0.3, x_obs=[])
    r = _run("two-wheel-fig8c-dynamic", **kw)
    smooth = _run("two-wheel-fig8c-dynamic", tend=0.3, x_obs=[], irregularity="none")
    off = r.P[:, 1:] <= 0.0
    assert np.count_nonzero(off[0] & ~off[1]) > 10 and np.count_nonzero(off[1] & ~off[0]) > 10
    assert not r.flagged.any() and r.iterations.max() <= 10
    spec = wheelrail.builtin("two-wheel-fig8c-dynamic").vehicle.spec
    wheels = list(spec.wheels)
    xi = r.w[wheels] - r.u_rail
    assert np.max(np.abs(r.P - 98.92e9 * np.clip(xi, 0, None) ** 1.5)) <= 1e-6 * P0
    assert np.mean(r.iterations[1:]) <= 1.3 * np.mean(smooth.iterations[1:])
    s = wheelrail.builtin("two-wheel-fig8c-dynamic")
    ref, _ = reference_run(s.track.params, s.track.v, two_chains(2.5), 0.3, 2.5e-5, contact="hertz", C_H=s.contact.C_H,
                           irregularity=lambda xx: np.interp(xx, x, z), initial="rest")
    late_r, late_ref = r.t > 0.15, ref.t > 0.15
    for i in range(2):
        got, want = contact_loss_intervals(r.t, r.P[i]), contact_loss_intervals(ref.t, ref.P[i])
        assert len(got) == len(want) >= 1
        assert np.max(np.abs(np.array(got) - np.array(want))) <= 1.5 * s.run.step
        peak, peak_ref = r.P[i, late_r].max(), ref.P[i, late_ref].max()
        assert peak > 2 * P0 and peak == pytest.approx(peak_ref, rel=0.02)
        impulse = np.trapezoid(r.P[i, late_r], r.t[late_r])
        assert impulse == pytest.approx(np.trapezoid(ref.P[i, late_ref], ref.t[late_ref]), rel=1e-3)


# ------------------------------------------------------------------------------------------
# the n-wheel implicit contact solve
# ------------------------------------------------------------------------------------------
_LAWS = st.sampled_from(["hertz", "hertz", "linear", "permanent"])


@settings(max_examples=200, deadline=None)
@given(laws=st.lists(_LAWS, min_size=2, max_size=4), seed=st.integers(0, 2**32 - 1),
       coupling=st.floats(0.0, 0.9))
def test_n_wheel_contact_solve_satisfies_every_law(laws, seed, coupling) -> None:
    """Random step compliances S (symmetric positive definite, wheel-dominated diagonal
    ~1e-11..1e-9 m/N as in Newmark steps, off-diagonal up to 0.9 of it) and gaps d of either
    sign: the forces returned satisfy each wheel's law to the solve's 1e-14 tolerance, scaled
    by the condition of the Newton system (a Hertz wheel in tension carries exactly 0)."""
    rng = np.random.default_rng(seed)
    n = len(laws)
    diag = 10.0 ** rng.uniform(-11, -9, n)
    B = rng.standard_normal((n, n))
    C = B @ B.T
    C = C / np.sqrt(np.outer(np.diag(C), np.diag(C)))  # a correlation matrix: SPD
    S = np.sqrt(np.outer(diag, diag)) * ((1 - coupling) * np.eye(n) + coupling * C)
    d = rng.uniform(-1e-4, 3e-4, n)
    contacts = tuple(ContactParams(law, 98.92e9, 1.5e9) for law in laws)
    P = solve_implicit_contacts(contacts, d, S)
    xi = d - S @ P
    scale = max(np.abs(d / np.diag(S)).max(), np.abs(P).max())
    tol = 1e-10 * scale
    for i, law in enumerate(laws):
        if law == "permanent":
            assert abs(xi[i]) / S[i, i] <= tol
        elif law == "linear":
            assert abs(P[i] - 1.5e9 * xi[i]) <= tol
        else:
            assert P[i] >= 0.0
            assert abs(P[i] - 98.92e9 * max(xi[i], 0.0) ** 1.5) <= tol


def test_n_wheel_solve_with_a_diagonal_compliance_is_the_scalar_solve() -> None:
    """Uncoupled wheels (diagonal S): each force is the one-wheel implicit solve, bit for bit."""
    contacts = (ContactParams("hertz", 98.92e9), ContactParams("hertz", 98.92e9), ContactParams("linear", k_c=1.5e9))
    d, s = np.array([2e-4, -1e-5, 1e-4]), np.array([3e-10, 1e-10, 5e-10])
    P = solve_implicit_contacts(contacts, d, np.diag(s))
    assert P.tolist() == [solve_implicit_contact(c, d[i], s[i]) for i, c in enumerate(contacts)]
