"""Each interface update on small linear fixed-point problems whose answer is known."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wheelrail.cosim.coupling.updates import IQNILS, Aitken, ConstantRelaxation, FixedPoint


def iterate(update, F, x0, tol=1e-12, max_it=200):
    """Run x <- update(x, F(x)); return (x, iterations, residual history)."""
    update.begin_step()
    x = np.array(x0, dtype=float)
    hist = []
    for k in range(1, max_it + 1):
        xt = F(x)
        r = float(np.linalg.norm(xt - x))
        hist.append(r)
        if r <= tol * max(1.0, float(np.linalg.norm(xt))):
            return x, k, hist
        if not np.all(np.isfinite(xt)) or r > 1e30:
            return x, k, hist
        x = update.update(x, xt)
    return x, max_it, hist


def scalar_loop(gain: float, b: float = 1.0):
    """F(x) = b - gain*x: a loop with gain `gain`; fixed point b/(1+gain)."""
    return (lambda x: b - gain * x), b / (1.0 + gain)


def test_fixed_point_converges_for_weak_loop():
    F, xs = scalar_loop(0.5)
    x, k, _ = iterate(FixedPoint(), F, [0.0])
    assert x[0] == pytest.approx(xs, rel=1e-10)


def test_fixed_point_diverges_for_loop_gain_70():
    F, xs = scalar_loop(70.0)
    _, _, hist = iterate(FixedPoint(), F, [0.0], max_it=20)
    assert hist[-1] > 1e20 * hist[0] or not np.isfinite(hist[-1])


@pytest.mark.parametrize("omega, converges", [(0.02, True), (0.03, False)])
def test_constant_relaxation_bound_for_gain_70(omega, converges):
    """x <- x + w (F(x) - x) contracts iff |1 - w (1 + 70)| < 1, i.e. w < 2/71 = 0.0282."""
    F, xs = scalar_loop(70.0)
    x, k, hist = iterate(ConstantRelaxation(omega), F, [0.0], max_it=2000)
    if converges:
        assert x[0] == pytest.approx(xs, rel=1e-9)
    else:
        assert hist[-1] > hist[0]


def test_aitken_converges_fast_on_gain_70():
    F, xs = scalar_loop(70.0)
    x, k, _ = iterate(Aitken(omega0=0.01), F, [0.0])
    assert x[0] == pytest.approx(xs, rel=1e-10)
    assert k <= 4  # linear scalar problem: the secant is exact after two evaluations


def test_iqn_ils_solves_linear_system_in_n_plus_one_iterations():
    rng = np.random.default_rng(1)
    n = 4
    A = rng.normal(size=(n, n)) * 5.0  # far from contractive
    b = rng.normal(size=n)
    F = lambda x: A @ x + b  # noqa: E731
    xs = np.linalg.solve(np.eye(n) - A, b)
    x, k, _ = iterate(IQNILS(reuse=0, omega0=0.01), F, np.zeros(n))
    np.testing.assert_allclose(x, xs, rtol=1e-9, atol=1e-12)
    assert k <= n + 2  # n secant directions span the space (+ first and final evaluation)


def test_iqn_ils_reuse_gives_newton_from_the_first_iteration_of_the_next_step():
    F, xs = scalar_loop(70.0)
    upd = IQNILS(reuse=2, omega0=0.01)
    iterate(upd, F, [0.0])  # step 1 learns the secant
    F2, xs2 = scalar_loop(70.0, b=1.3)  # the next step: same Jacobian, new right-hand side
    x, k, _ = iterate(upd, F2, [xs])
    assert x[0] == pytest.approx(xs2, rel=1e-10)
    assert k == 2  # one update with the reused Jacobian is exact for a linear loop


def test_iqn_ils_without_reuse_forgets():
    F, xs = scalar_loop(70.0)
    upd = IQNILS(reuse=0, omega0=0.01)
    iterate(upd, F, [0.0])
    F2, xs2 = scalar_loop(70.0, b=1.3)
    _, k, _ = iterate(upd, F2, [xs])
    assert k >= 3


def test_iqn_ils_nonlinear_scalar_problem():
    """x = F(x) with F nonlinear (a Hertz-like 3/2 power): quasi-Newton converges superlinearly."""
    F = lambda x: 100.0 * np.maximum(1.0 - 0.01 * x, 0.0) ** 1.5  # noqa: E731
    x, k, hist = iterate(IQNILS(reuse=0, omega0=0.01), F, [0.0])
    assert abs(F(x)[0] - x[0]) < 1e-9
    assert k <= 8


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5])
def test_relaxation_factor_is_validated(bad):
    with pytest.raises(ValueError, match="omega"):
        ConstantRelaxation(bad)


def test_bracketed_update_handles_a_saturating_loop():
    """F(x) = max(0, 1 - 70 x)-like loop whose root sits on the kink (P = 0 once the wheel
    lifts off): a secant learned in contact overshoots; the bracket catches it."""
    from wheelrail.cosim.coupling.safeguards import Bracketed

    F = lambda x: np.maximum(-0.5 - 70.0 * x, 0.0)  # noqa: E731  (root x* = 0, on the kink)
    upd = Bracketed(IQNILS(reuse=1, omega0=0.01))
    iterate(upd, lambda x: 1.0 - 70.0 * x, [0.0])  # learn the in-contact secant first
    x, k, _ = iterate(upd, F, [0.2], tol=1e-14)
    assert abs(x[0]) < 1e-12 and k <= 6


def test_bracketed_update_keeps_quasi_newton_speed_inside_the_bracket():
    from wheelrail.cosim.coupling.safeguards import Bracketed

    F, xs = scalar_loop(70.0)
    x, k, _ = iterate(Bracketed(IQNILS(reuse=0, omega0=0.01)), F, [0.0])
    assert x[0] == pytest.approx(xs, rel=1e-10) and k <= 4


_finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 12).flatmap(lambda n: st.tuples(*[st.lists(s, min_size=n, max_size=n) for s in (
    _finite, _finite, st.floats(1e-12, 10.0))])), st.floats(1e-14, 1e-2))
def test_convergence_measure_is_the_largest_ratio_of_the_values(values, rtol):
    """residual = max_i |new_i - old_i| / (atol_i + rtol |new_i|), converged when <= 1."""
    from wheelrail.cosim.coupling.convergence import ConvergenceMeasure

    new, old, atol = (np.array(v) for v in values)
    ratio, ok = ConvergenceMeasure(rtol, tuple(atol)).measure(old, new)
    want = float(np.max(np.abs(new - old) / (atol + rtol * np.abs(new))))
    assert ratio == want and ok == (want <= 1.0)


@pytest.mark.parametrize("where", [0, 1, 2])
def test_convergence_measure_of_a_nan_value_is_not_converged(where):
    from wheelrail.cosim.coupling.convergence import ConvergenceMeasure

    new = np.array([1.0, 2.0, 3.0])
    new[where] = np.nan
    ratio, ok = ConvergenceMeasure(1e-10, (1e-6,) * 3).measure(np.ones(3), new)
    assert np.isnan(ratio) and not ok


def test_iqn_ils_qr_filter_drops_a_column_collinear_with_a_newer_one():
    """Columns newest first: v1 = (1, 0), then v2 = (1, 1e-9) adds a new direction of 1e-9 of
    its norm, below filter_eps: dropped, so its (huge) image w2 takes no part; a = -r . v1."""
    import math

    from wheelrail.cosim.coupling.updates import secant_proposal, unit

    def column(v, w):
        norm = math.sqrt(v[0] ** 2 + v[1] ** 2)
        return v, w, norm, unit(v, norm)

    cols = [column([1.0, 0.0], [2.0, 3.0]), column([1.0, 1e-9], [1e12, 1e12])]
    x_tilde, r = [10.0, 20.0], [0.5, 0.25]
    got = secant_proposal(x_tilde, [-b for b in r], cols, 1e-6, math.sqrt)
    assert got == [10.0 - 0.5 * 2.0, 20.0 - 0.5 * 3.0]
    kept = secant_proposal(x_tilde, [-b for b in r], cols, 1e-10, math.sqrt)  # a finer filter keeps it
    assert abs(kept[0]) > 1e12


def test_iqn_ils_reuse_solves_the_next_step_of_a_linear_loop_at_once():
    """n = 3 values: a step of the linear loop x = b - G x learns G's n secants; the next
    step (same G, new b) is solved by its first update with the reused columns."""
    rng = np.random.default_rng(7)
    n = 3
    G = np.eye(n) * 50.0 + rng.normal(0.0, 5.0, (n, n))
    upd = IQNILS(reuse=1, omega0=0.01)
    b = rng.normal(1.0, 0.2, n)
    iterate(upd, lambda x: b - G @ x, np.zeros(n))
    b2 = rng.normal(1.0, 0.2, n)
    xs2 = np.linalg.solve(np.eye(n) + G, b2)
    x, k, _ = iterate(upd, lambda x: b2 - G @ x, xs2 + 1e-3)
    np.testing.assert_allclose(x, xs2, rtol=1e-9)
    assert k == 2


@pytest.mark.parametrize("bad", [-0.1, 1.0, 2.0])
def test_iqn_ils_filter_is_validated(bad):
    with pytest.raises(ValueError, match="filter_eps"):
        IQNILS(filter_eps=bad)
