"""The discrete track's built-ins (issue 22, point 4): each runs from static equilibrium, P's
mean over whole bays in the steady state is the applied 100 kN, and P is second order in the
step.  The whole runs of the Timoshenko built-ins are slow (`-m slow`)."""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail import builtin, run_scenario

BUILTINS = ("sleepers-wheel-v30", "sleepers-wheel-v50", "sleepers-wheel-v100", "sleepers-wheel-v50-eb",
            "sleepers-wheel-v50-midspan", "sleepers-two-wheel-v50", "sleepers-wheel-flat")
P_APPLIED = 1e5  # N: single_wheel_100kN.toml's (and two_wheels_100kN.toml's) G


def test_the_builtins_are_shipped_with_the_issues_settings():
    for name in BUILTINS:
        s = builtin(name)
        assert s.track.track_model == "discrete" and s.run.initial == "static" and s.run.tend >= 0.2
        assert s.run.step <= 2e-5 and s.P0 == P_APPLIED and s.contact.law == "hertz" and s.contact.C_H == 98.92e9
        assert s.irregularity.kind == "none" and not s.irregularity.psd
    assert builtin("sleepers-wheel-v50-eb").track.discrete.rail == "euler-bernoulli"
    assert builtin("sleepers-wheel-v50-midspan").track.bay_x0 == 0.3
    assert builtin("sleepers-two-wheel-v50").trailing == (0.0, 2.5)
    assert builtin("sleepers-wheel-flat").irregularity.wheel_flats()[0] is not None


@pytest.mark.parametrize("name", BUILTINS)
def test_each_builtin_runs_from_static_equilibrium(name):
    s = builtin(name).replace(tend=0.002, backend="direct")
    r = run_scenario(s).result
    assert r.t.size == 101 and np.all(np.isfinite(r.P))
    np.testing.assert_array_equal(r.P[:, 0], P_APPLIED)
    if s.n_contacts == 1:  # the static deflection k^-1(bay_x0) P (two wheels: plus the other's)
        assert r.w0[0, 0] == pytest.approx(s.w_static, rel=1e-12)
    # the start's transient stays within 96.7-102.3 kN (docs/discrete-track.md, the first 0.06 s)
    assert np.max(np.abs(r.P - P_APPLIED)) < 0.05 * P_APPLIED


def _mean_over_bays(s, r, wheel: int = 0) -> float:
    """P's mean over the whole bays of the run's second half (trapezoidal, the bay's ends included)."""
    d, v = s.track.sleeper_spacing, s.track.v
    x = s.track.bay_x0 + v * r.t - s.trailing[wheel]
    first = np.ceil(x[r.t.size // 2] / d) * d
    last = first + np.floor((x[-1] - first) / d) * d
    inside = (x >= first - 1e-9) & (x <= last + 1e-9)
    return float(np.trapezoid(r.P[wheel, inside], x[inside]) / (x[inside][-1] - x[inside][0]))


def test_steady_mean_over_bays_is_the_applied_force_eb():
    s = builtin("sleepers-wheel-v50-eb").replace(backend="direct")
    r = run_scenario(s).result
    assert abs(_mean_over_bays(s, r) - P_APPLIED) < 1e-4 * P_APPLIED


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in BUILTINS if n != "sleepers-wheel-flat"])
def test_steady_mean_over_bays_is_the_applied_force(name):
    s = builtin(name).replace(backend="direct")
    r = run_scenario(s).result
    for wheel in range(s.n_contacts):
        assert abs(_mean_over_bays(s, r, wheel) - P_APPLIED) < 1e-4 * P_APPLIED


def test_second_order_in_the_step():
    """sleepers-wheel-v50-eb over 2 ms: P at t = 0.48..1.92 ms (on every step's grid) against
    h = 5e-6 s (its own error 1/16 of the finest step's)."""
    base = builtin("sleepers-wheel-v50-eb").replace(backend="direct", tend=0.002)
    marks = np.array([6, 12, 18, 24]) * 8e-5

    def at_marks(h: float) -> np.ndarray:
        r = run_scenario(base.replace(step=h)).result
        return r.P[0, np.rint(marks / h).astype(int)]

    ref = at_marks(5e-6)
    errors = [np.max(np.abs(at_marks(h) - ref)) for h in (8e-5, 4e-5, 2e-5)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.8), (errors, orders)


def test_the_flat_loses_contact_and_hits_back():
    """sleepers-wheel-flat (the EB rail: its ring sets up in ~1 s) over the flat's first pass
    (it meets the rail at x = 3 m, t = 0.06 s): the Hertz contact opens (P = 0 exactly, the
    unilateral law) and the wheel lands with an impact of more than twice its load."""
    s = builtin("sleepers-wheel-flat").replace(tend=0.07, backend="direct", rail_beam="euler-bernoulli")
    P = run_scenario(s).result.P[0]
    lost = P == 0.0
    assert lost.any() and not lost[: int(0.055 / s.run.step)].any()  # only once the flat arrives
    assert P.max() > 2.0 * P_APPLIED
    assert P[-1] > 0.0  # back on the rail
