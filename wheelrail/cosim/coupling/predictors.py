"""Predictors of each step's first guess of the interface values (the coupling's x_0).

The coupling iterates from a prediction of the step's interface values made from the values
accepted at earlier steps; the better the prediction, the fewer evaluations a step needs.

* :class:`PolynomialPredictor`: extrapolation of order 0, 1 or 2 through the last accepted
  values (``extrapolation``); exact for forces that are polynomial in time.
* :class:`LinearPredictor`: linear prediction (an autoregressive model
  x_t = sum_k a_k x_{t-k} + c with coefficients shared by the interface values, fitted by
  least squares over the recent steps), which also follows lightly damped oscillations that
  a low-order polynomial misses: a bogie's wheels ring in a mode of ~790 Hz, 16 steps per
  period at the default step, where the quadratic extrapolation is off by 10 N. It falls
  back to the polynomial predictor whenever that has predicted the recent steps better.
  Used for several contacts with the default ``extrapolation = 2`` (docs/coupling.md).
"""
from __future__ import annotations

import math

import numpy as np


class PolynomialPredictor:
    """Extrapolation of order 0, 1 or 2 through the last accepted values."""

    def __init__(self, order: int, size: int) -> None:
        self.order, self.size = order, size
        self.history: list[list[float]] = []  # the last three accepted interface values, newest last

    def remember(self, x: np.ndarray, values: list[float] | None = None) -> None:
        """Accept x (``values``: x as plain floats, if the caller has them)."""
        hist = self.history
        hist.append(x.tolist() if values is None else values)
        if len(hist) > 3:
            del hist[0]

    def predict_values(self) -> list[float]:
        """:meth:`predict` as plain floats: the IEEE operations of the array expressions
        3 (x1 - x2) + x3 and 2 x1 - x2, without numpy's cost per call."""
        hist, order = self.history, self.order
        if not hist:
            return [0.0] * self.size
        if order >= 2 and len(hist) >= 3:
            return [3.0 * (a - b) + c for a, b, c in zip(hist[-1], hist[-2], hist[-3])]
        if order >= 1 and len(hist) >= 2:
            return [2.0 * a - b for a, b in zip(hist[-1], hist[-2])]
        return list(hist[-1])

    def predict(self) -> np.ndarray:
        return np.array(self.predict_values())


class LinearPredictor:
    """Linear prediction of ``order`` with a constant, its coefficients shared by the
    interface values and refitted every ``refit`` steps by least squares over the last
    ``window`` steps; the prediction of whichever of it and ``fallback`` has the smaller
    recent error (an exponential average of each one's max-norm error, weight ``memory``).

    Costs one small least-squares fit every ``refit`` steps; the predictions themselves are
    a dot product per value.
    """

    def __init__(self, fallback: PolynomialPredictor, order: int = 8, window: int = 40, refit: int = 10,
                 memory: float = 0.8) -> None:
        self.fallback, self.order, self.window, self.refit, self.memory = fallback, order, window, refit, memory
        self.size = fallback.size
        self._hist = np.zeros((window + order, self.size))  # the last window + order accepted values, newest last
        self._count = 0  # how many of them are filled (the last rows)
        self._lags = np.zeros((self.size, order))  # x_{t-1} .. x_{t-order}, one row per value
        self._coef: tuple[np.ndarray, np.float64] | None = None  # (a_1 .. a_order, c)
        self._since_fit = 0
        self._made: tuple[list[float], list[float]] | None = None  # (linear, fallback) predictions of this step
        self._error = [np.inf, np.inf]  # recent error of the linear prediction, of the fallback

    def remember(self, x: np.ndarray) -> None:
        xl = x.tolist()
        if self._made is not None:  # score both predictions of the step just accepted
            m = self.memory
            for i, guess in enumerate(self._made):
                err = max(abs(g - v) for g, v in zip(guess, xl))
                self._error[i] = err if not math.isfinite(self._error[i]) else m * self._error[i] + (1.0 - m) * err
            self._made = None
        self.fallback.remember(x, xl)
        if not all(map(math.isfinite, xl)):  # an accepted value that is not finite: start the history again
            self._count = 0
            self._coef = None
            return
        hist, lags = self._hist, self._lags
        hist[:-1] = hist[1:]  # numpy copies overlapping slices correctly
        hist[-1] = x
        lags[:, 1:] = lags[:, :-1]
        lags[:, 0] = x
        self._count = min(self._count + 1, hist.shape[0])
        self._since_fit += 1
        if self._count == hist.shape[0] and (self._coef is None or self._since_fit >= self.refit):
            self._fit()

    def _fit(self) -> None:
        p, H = self.order, self._hist  # (T, n), newest last
        T = H.shape[0]
        # rows (t, i): x_{t-1, i} .. x_{t-p, i} for t = p .. T-1
        rows = np.arange(T - p)[:, None] + np.arange(p - 1, -1, -1)[None, :]  # H row of lag k at t: t - k
        A = np.empty(((T - p) * H.shape[1], p + 1))
        A[:, :p] = H[rows].transpose(0, 2, 1).reshape(-1, p)
        A[:, p] = 1.0
        b = H[p:].reshape(-1)
        scale = np.abs(A).max(axis=0)
        scale[scale == 0.0] = 1.0
        try:
            coef = np.linalg.lstsq(A / scale, b, rcond=None)[0] / scale
        except np.linalg.LinAlgError:  # the SVD did not converge: keep the polynomial predictor
            coef = None
        # (a_1 .. a_order, c), kept apart: the slices of one array, the same values
        self._coef = (coef[:p], coef[p]) if coef is not None and np.all(np.isfinite(coef)) else None
        self._since_fit = 0

    def predict(self) -> np.ndarray:
        poly = self.fallback.predict_values()
        coef = self._coef
        if coef is None or self._count < self.order:
            return np.array(poly)
        a, c = coef
        linear = self._lags @ a + c
        made = (linear.tolist(), poly)
        if not all(map(math.isfinite, made[0])):
            return np.array(poly)
        self._made = made
        return linear if self._error[0] < self._error[1] else np.array(poly)


def make_predictor(extrapolation: int, size: int, n_contacts: int) -> PolynomialPredictor | LinearPredictor:
    """The predictor of a coupling of ``size`` interface values: the polynomial one of order
    ``extrapolation``, with linear prediction on top for several contacts at the default
    order 2 and Gauss-Seidel ordering, where the interface values are the wheels' forces, one
    unit (one contact keeps the polynomial predictor alone: its results stay as they were; the
    Jacobi ordering's forces and displacements would not share one model's constant)."""
    poly = PolynomialPredictor(extrapolation, size)
    return LinearPredictor(poly) if n_contacts > 1 and size == n_contacts and extrapolation == 2 else poly
