"""What a batch keeps of each case while it runs: running summary numbers for every case
(memory B x a few numbers, whatever the number of steps) and full series for a chosen few.

The running numbers are the ones :func:`wheelrail.io.results.summary` takes from the full
series, accumulated point by point in the same arithmetic: maxima and minima over every
point, the contact-loss intervals (runs of points t > t0 with P <= 0; their lengths summed
in time order), the iteration counts of the steps and the flagged points.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..master import SimulationResult
from .device import to_host as _host


class Recorder:
    """Running metrics of B cases over the points 0..n of the time grid ``t``, and the full
    series of the cases ``series`` (indices): :attr:`results`, one SimulationResult each (one
    contact), recorded in place (its wall time and status are the caller's to fill in)."""

    def __init__(self, B: int, t: np.ndarray, n_dofs: int, series: Sequence[int] = (), xp: Any = np) -> None:
        self.xp, self.t_host = xp, np.asarray(t)
        self.t = xp.asarray(self.t_host)
        n = self.t_host.size
        self.w0_max, self.P_max, self.P_min = xp.full(B, -np.inf), xp.full(B, -np.inf), xp.full(B, np.inf)
        self.run_start = xp.full(B, -1, dtype=np.int64)  # first point of the running contact loss
        self.loss_sum = xp.zeros(B)  # sum of (t_end - t_start) of the finished intervals [s]
        self.loss_count = xp.zeros(B, dtype=np.int64)
        self.it_sum = xp.zeros(B, dtype=np.int64)
        self.it_max = xp.zeros(B, dtype=np.int64)
        self.flagged = xp.zeros(B, dtype=np.int64)
        sel = np.asarray(series, dtype=np.intp)
        # the selected cases side by side: (w0, z, u_rail, P) x case x 1 contact x point, w, iterations, flags
        contact, w = np.empty((4, sel.size, 1, n)), np.empty((sel.size, n_dofs, n))
        iterations, flagged = np.zeros((sel.size, n), dtype=int), np.zeros((sel.size, n), dtype=bool)
        self._series = contact, w, iterations, flagged
        self.results = [SimulationResult(self.t_host, *contact[:, j], w[j], iterations[j], flagged[j], math.nan)
                        for j in range(sel.size)]
        self._sel = xp.asarray(sel)

    def point(self, k: int, alive: Any, w0: Any, z: Any, u: Any, P: Any, w: Any, iterations: Any,
              converged: Any) -> None:
        """Record point k of the cases where ``alive`` (bool mask) holds."""
        xp, where = self.xp, self.xp.where
        self.w0_max = where(alive, xp.maximum(self.w0_max, w0), self.w0_max)
        self.P_max = where(alive, xp.maximum(self.P_max, P), self.P_max)
        self.P_min = where(alive, xp.minimum(self.P_min, P), self.P_min)
        self.flagged += alive & ~converged
        if k > 0:
            self.it_sum += where(alive, iterations, 0)
            self.it_max = where(alive, xp.maximum(self.it_max, iterations), self.it_max)
            off = alive & (P <= 0.0)
            self._close(alive & ~off & (self.run_start >= 0), k - 1)
            self.run_start = where(off & (self.run_start < 0), k, self.run_start)
        if self._sel.size:
            (contact, w_all, its, flags), sel = self._series, self._sel
            for row, values in enumerate((w0, z, u, P)):  # SimulationResult's order
                contact[row, :, 0, k] = _host(xp, values[sel])
            w_all[:, :, k] = _host(xp, w[sel])
            its[:, k] = _host(xp, iterations[sel])
            flags[:, k] = ~_host(xp, converged[sel])

    def _close(self, ending: Any, k_end: int) -> None:
        """End the contact-loss intervals of ``ending`` at point k_end."""
        if not bool(ending.any()):
            return
        start = self.xp.where(ending, self.run_start, 0)
        self.loss_sum = self.xp.where(ending, self.loss_sum + (self.t[k_end] - self.t[start]), self.loss_sum)
        self.loss_count += ending
        self.run_start = self.xp.where(ending, -1, self.run_start)

    def finish(self, alive: Any) -> None:
        """Close the intervals still open at the last point."""
        self._close(alive & (self.run_start >= 0), self.t_host.size - 1)

    def metrics(self, h: float) -> dict[str, np.ndarray]:
        """Per case (host arrays): w0_max, P_max, P_min [m, N]; contact_loss_s [s] (sum of
        the interval lengths plus h per interval); iterations_sum, iterations_max over the
        steps; flagged points."""
        xp = self.xp
        loss = self.loss_sum + h * self.loss_count
        out = {"w0_max": self.w0_max, "P_max": self.P_max, "P_min": self.P_min, "contact_loss_s": loss,
               "iterations_sum": self.it_sum, "iterations_max": self.it_max, "flagged": self.flagged}
        return {k: np.asarray(_host(xp, v)) for k, v in out.items()}
