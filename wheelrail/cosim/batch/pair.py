"""Track and vehicle of B one-wheel cases as one batched fixed point P -> u_rail -> P.

:class:`BatchPair` is what the in-process pair of :mod:`wheelrail.cosim.direct` does in a
loop solve (Gauss-Seidel order: the track takes the guess P, the vehicle the track's u_rail),
for B cases at once: the evaluation at the start (both components' initial states), the
evaluations at a communication point (the pending step of both, taken with the guess), and
the acceptance of the last evaluation as the new state.  The step-iteration scheme gives
the same numbers (the components run the same pure steps on the same values).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from track_model.batch import BatchDynamic, BatchIrregularity, BatchQuasiStatic
from vehicle_model.batch import BatchContact, BatchNewmark
from vehicle_model.linear import LinearVehicle
from vehicle_model.newmark import initial_state
from vehicle_model.params import ContactParams, InitialState

from .device import to_host
from .loop import ALL


@dataclass(frozen=True, eq=False)
class BatchCases:
    """The physics of B compatible one-wheel cases (same vehicle size, track model, hold
    and time grid; everything else per case).

    track         quasi-static (alpha0 per case) or dynamic (padded pole sets)
    vehicle       stacked Newmark matrices; contact: each case's law and constants
    irregularity  z(v t) per case
    vehicles, contacts, initial   per case, for the initial states (rest or static)
    """

    track: BatchQuasiStatic | BatchDynamic
    vehicle: BatchNewmark
    contact: BatchContact
    irregularity: BatchIrregularity
    vehicles: Sequence[LinearVehicle]
    contacts: Sequence[ContactParams]
    initial: Sequence[InitialState]

    @property
    def B(self) -> int:
        return self.vehicle.B

    @property
    def n_dofs(self) -> int:
        return self.vehicle.n_dofs


class BatchPair:
    """The coupled track and vehicle of :class:`BatchCases`; ``last_*`` hold each case's
    latest evaluation (guess x, w0, u_rail, P): what the components output at that point."""

    def __init__(self, cases: BatchCases, xp: Any = np) -> None:
        self.cases, self.xp = cases, xp
        B = cases.B
        self.dynamic = isinstance(cases.track, BatchDynamic)
        self.static = np.array([i is InitialState.STATIC for i in cases.initial], bool)
        self.last_x, self.last_w0, self.last_u, self.last_P = (xp.zeros(B) for _ in range(4))
        self.z = xp.zeros(B)
        self.X = xp.zeros((B, 3 * cases.n_dofs))
        self.r = xp.zeros((B, cases.track.n), complex) if self.dynamic else None
        self.P_track = xp.zeros(B)
        self._base = self._X_pred = self._Xw = None

    # -- the start --------------------------------------------------------------------
    def begin_initial(self, k: int = 0) -> None:
        self.z = self.cases.irregularity.at(k)

    def evaluate_initial(self, x: Any, idx: Any) -> Any:
        """F(x) at the start: the track's initial state under P = x, the vehicle's on the
        rail it gives (rest: P from the initial compression; static: its equilibrium)."""
        c = self.cases
        w0 = c.track.deflection(c.track.initial(x, idx), idx) if self.dynamic else c.track.deflection(x, idx)
        u = w0 + self.z[idx]
        P = c.contact.force(-u, idx)
        cases = np.arange(c.B)[idx] if isinstance(idx, slice) else np.asarray(to_host(self.xp, idx))
        static = self.static[cases]
        if static.any():
            u_host = np.asarray(to_host(self.xp, u))
            values = [initial_state(c.vehicles[i], c.contacts[i], InitialState.STATIC, float(u_host[j])).P
                      for j, i in zip(np.nonzero(static)[0], cases[static])]
            P[self.xp.asarray(np.nonzero(static)[0])] = self.xp.asarray(np.array(values))
        self._keep(idx, x, w0, u, P)
        return P

    def accept_initial(self, alive: Any) -> None:
        """The start states from each case's last evaluation."""
        c, xp = self.cases, self.xp
        if self.dynamic:
            self.r = c.track.initial(self.last_x, ALL)
        u = np.asarray(to_host(xp, self.last_u))
        X = np.zeros((c.B, 3 * c.n_dofs))
        cases = np.arange(c.B)[alive] if isinstance(alive, slice) else np.asarray(to_host(xp, alive))
        for i in cases:
            X[i] = initial_state(c.vehicles[i], c.contacts[i], c.initial[i], float(u[i])).X
        self.X = xp.asarray(X)
        self.P_track = self.last_x.copy()

    # -- a communication point --------------------------------------------------------
    def begin_step(self, k: int) -> None:
        """The parts of the pending step that do not depend on the guess: z at point k,
        the track's E r (+ G0 P_start), the vehicle's prediction."""
        c = self.cases
        self.z = c.irregularity.at(k)
        if self.dynamic:
            c.track.begin(self.r, self.P_track)
        self._X_pred = c.vehicle.predict(self.X)
        self._Xw = c.vehicle.wheel_of(self._X_pred)

    def evaluate(self, x: Any, idx: Any) -> Any:
        """F(x) at the communication point: both pending steps taken with the guess x."""
        c = self.cases
        w0 = c.track.evaluate(x, idx) if self.dynamic else c.track.deflection(x, idx)
        u = w0 + self.z[idx]
        P = c.contact.solve(self._Xw[idx] - u, idx)
        self._keep(idx, x, w0, u, P)
        return P

    def accept(self) -> None:
        """Both pending steps, taken with each case's last evaluation, become the states."""
        if self.dynamic:
            self.r = self.cases.track.advance(self.last_x, self.r)
        self.P_track = self.last_x.copy()
        self.X = self.cases.vehicle.finish(self._X_pred, self.last_P, self.X)

    def _keep(self, idx: Any, x: Any, w0: Any, u: Any, P: Any) -> None:
        self.last_x[idx], self.last_w0[idx], self.last_u[idx], self.last_P[idx] = x, w0, u, P

    @property
    def w(self) -> Any:
        """Vehicle displacements w[1..N] [m] of every case (B, N)."""
        return self.X[:, : self.cases.n_dofs]
