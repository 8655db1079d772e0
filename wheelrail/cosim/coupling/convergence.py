"""Convergence measures for the interface residual (preCICE-style, one object each)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConvergenceMeasure:
    """Converged when |x_new - x_old| <= atol + rtol*|x_new| for every interface value.

    rtol  relative tolerance (-)
    atol  absolute tolerance per interface value, in that value's unit (the paper's eps)
    The returned residual is max_i |x_new - x_old|_i / (atol_i + rtol*|x_new|_i): <= 1 means
    converged.
    """

    rtol: float
    atol: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "_atol", np.asarray(self.atol, dtype=float))

    def measure(self, old: np.ndarray, new: np.ndarray) -> tuple[float, bool]:
        if new.size == 1:
            n = float(new[0])
            ratio = abs(n - float(old[0])) / (self.atol[0] + self.rtol * abs(n))
            return ratio, ratio <= 1.0
        if new.size <= 8:  # a few wheels: plain floats (the same IEEE operations, the same bits)
            rtol, ratio = self.rtol, None
            for a, b, at in zip(new.tolist(), old.tolist(), self.atol):
                r = abs(a - b) / (at + rtol * abs(a))
                if ratio is None or r > ratio:  # max() of them, a NaN where max() would keep it
                    ratio = r
            return ratio, ratio <= 1.0
        bound = self._atol + self.rtol * np.abs(new)
        ratio = float(np.max(np.abs(new - old) / bound))
        return ratio, ratio <= 1.0
