"""The predictors of each step's first guess (wheelrail.cosim.coupling.predictors)."""
from __future__ import annotations

import numpy as np

from wheelrail.cosim.coupling.predictors import LinearPredictor, PolynomialPredictor, make_predictor


def _feed(predictor, series: np.ndarray) -> np.ndarray:
    """Predict every value of ``series`` (steps x values) from the ones before; the errors."""
    errors = []
    for x in series:
        errors.append(np.max(np.abs(predictor.predict() - x)))
        predictor.remember(x.copy())
    return np.array(errors)


def test_polynomial_predictor_is_exact_for_a_quadratic():
    t = np.arange(20) * 8e-5
    series = np.column_stack([1e5 + 3e6 * t - 2e9 * t * t])
    err = _feed(PolynomialPredictor(2, 1), series)
    assert np.max(err[3:]) <= 1e-9 * 1e5  # rounding of 3 (x1 - x2) + x3 at 1e5 N


def test_linear_predictor_follows_damped_ringing_that_the_quadratic_misses():
    """Two wheels' forces: a static load, a lightly damped 789 Hz ring and a 100 Hz one, sampled
    at 8e-5 s (16 steps per period of the fast mode). Such a signal obeys an exact linear
    recurrence of order 4 plus a constant, which the order-8 fit contains: once fitted the
    prediction errs by rounding only, where the quadratic extrapolation is off by tens of N.
    Measured: 1.6e-9 N against a median 47 N. Bound 1e-2 N (1e-7 of the load): the lags of a
    smooth signal are nearly collinear, a condition number up to ~1e8 times the rounding of
    1e5 N values, which another BLAS kernel may round differently."""
    t = np.arange(400) * 8e-5
    ring = np.exp(-30 * t) * np.cos(2 * np.pi * 789 * t) * 2e3 + np.exp(-5 * t) * np.sin(2 * np.pi * 100 * t) * 5e3
    series = np.column_stack([1e5 + ring, 1.1e5 - 0.7 * ring])
    lin = _feed(LinearPredictor(PolynomialPredictor(2, 2)), series)
    quad = _feed(PolynomialPredictor(2, 2), series)
    assert np.max(lin[100:]) <= 1e-7 * 1e5
    assert np.median(quad[100:]) > 10.0 and np.median(quad[100:]) > 1e3 * np.max(lin[100:])


def test_linear_predictor_falls_back_where_the_polynomial_predicts_better():
    """A force that jumps at random every few steps (impacts) has no linear recurrence: the
    linear predictor's recent error exceeds the polynomial's, and it answers with the
    polynomial prediction, never worse than it on average."""
    rng = np.random.default_rng(1)
    series = np.cumsum(rng.normal(0.0, 1.0, (300, 2)) * (rng.random((300, 1)) < 0.2), axis=0) * 1e3 + 1e5
    lin = _feed(LinearPredictor(PolynomialPredictor(1, 2)), series)
    poly = _feed(PolynomialPredictor(1, 2), series)
    assert np.mean(lin[100:]) <= 1.1 * np.mean(poly[100:])


def test_one_contact_keeps_the_polynomial_predictor():
    """One contact (or another extrapolation order) keeps the polynomial predictor alone, so
    the single-wheel built-ins give the numbers they always gave (docs/paper regenerates
    identically)."""
    assert type(make_predictor(2, 1, 1)) is PolynomialPredictor
    assert type(make_predictor(2, 2, 1)) is PolynomialPredictor  # Jacobi: P and u of one contact
    assert type(make_predictor(1, 2, 2)) is PolynomialPredictor
    assert type(make_predictor(2, 2, 2)) is LinearPredictor
    assert type(make_predictor(2, 4, 2)) is PolynomialPredictor  # Jacobi: forces and displacements


def test_a_value_that_is_not_finite_restarts_the_linear_history():
    """An accepted step that is not finite (a run going on after a failed step) does not
    reach the linear model: its history starts again and the polynomial prediction is in
    charge (finite again once its own three values are), no least squares on a NaN."""
    t = np.arange(100) * 8e-5
    series = np.column_stack([1e5 + 2e3 * np.cos(2 * np.pi * 789 * t)] * 2)
    predictor = LinearPredictor(PolynomialPredictor(2, 2))
    _feed(predictor, series[:60])
    predictor.remember(np.array([np.nan, 1e5]))
    assert predictor._coef is None and predictor._count == 0
    errors = _feed(predictor, series[60:])
    assert np.all(np.isfinite(errors[3:]))
