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


@settings(max_examples=300, deadline=None)
@given(st.integers(2, 12).flatmap(lambda n: st.tuples(*[st.lists(s, min_size=n, max_size=n) for s in (
    _finite, _finite, st.floats(1e-12, 10.0))])), st.floats(1e-14, 1e-2))
def test_convergence_measure_of_a_few_values_is_the_array_formula_to_the_bit(values, rtol):
    """The plain-float path for a few wheels does the array formula's IEEE operations in the
    same order, so it gives the same bits (not merely close ones)."""
    from wheelrail.cosim.coupling.convergence import ConvergenceMeasure

    new, old, atol = (np.array(v) for v in values)
    ratio, ok = ConvergenceMeasure(rtol, tuple(atol)).measure(old, new)
    want = float(np.max(np.abs(new - old) / (atol + rtol * np.abs(new))))
    assert ratio == want and ok == (want <= 1.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2**32 - 1), st.integers(0, 3))
def test_iqn_ils_of_a_few_values_in_floats_follows_the_array_path(n, seed, reuse):
    """IQN-ILS computes in plain floats up to SMALL interface values (a few wheels). On random
    linear loops x = b - G x over several steps (secants reused), every proposal agrees with
    the array path to rounding: 1e-9 of the proposal's size (a few ulps of each dot product,
    amplified by the conditioning of the filtered least squares, which the QR filter bounds
    at 1/filter_eps = 1e6). Measured: identical bits in 5400 proposals of 300 such loops."""
    import wheelrail.cosim.coupling.updates as updates

    rng = np.random.default_rng(seed)
    G = np.eye(n) * 50.0 + rng.normal(0.0, 5.0, (n, n))  # a stiff loop, like Hertz on the track
    small, array = IQNILS(reuse=reuse), IQNILS(reuse=reuse)
    for step in range(3):
        b = rng.normal(1.0, 0.2, n)
        small.begin_step()
        array.begin_step()
        x = rng.normal(0.0, 0.1, n)
        for _ in range(6):
            xt = b - G @ x
            got = small.update(x, xt)
            saved, updates.SMALL = updates.SMALL, 0
            try:
                want = array.update(x, xt)
            finally:
                updates.SMALL = saved
            assert np.max(np.abs(got - want)) <= 1e-9 * max(1.0, float(np.max(np.abs(want))))
            x = want
