"""Convergence measures for the interface residual (preCICE-style, one object each)."""
from __future__ import annotations

from dataclasses import dataclass
from math import isnan
from typing import Any

import numpy as np


def residual_ratio(old: Any, new: Any, atol: Any, rtol: Any) -> Any:
    """|x_new - x_old| / (atol + rtol |x_new|) of one interface value: <= 1 means converged.
    A float, or an array over a case axis (:mod:`wheelrail.cosim.batch.loop` calls it too)."""
    return abs(new - old) / (atol + rtol * abs(new))


@dataclass(frozen=True)
class ConvergenceMeasure:
    """Converged when |x_new - x_old| <= atol + rtol*|x_new| for every interface value.

    rtol  relative tolerance (-)
    atol  absolute tolerance per interface value, in that value's unit (the paper's eps)
    The returned residual is the largest :func:`residual_ratio` over the values (NaN if any is NaN):
    <= 1 means converged.  It computes in plain floats: the interface values are a few (one
    or two per wheel), where numpy's cost per call exceeds the arithmetic.
    """

    rtol: float
    atol: tuple[float, ...]

    def measure(self, old: np.ndarray, new: np.ndarray) -> tuple[float, bool]:
        rtol, worst = self.rtol, 0.0
        for a, b, at in zip(old.tolist(), new.tolist(), self.atol):
            r = residual_ratio(a, b, at, rtol)
            if r > worst or isnan(r):  # the largest; a NaN stays (nothing compares greater)
                worst = r
        return worst, worst <= 1.0
