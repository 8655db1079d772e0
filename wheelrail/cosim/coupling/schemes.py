"""Coupling schemes: each owns its iteration loop and reports per-step statistics.

* :class:`StepIteration` — save both states, exchange, step both, measure the interface
  residual, roll back and repeat (the paper's Fig. 3 per communication step).  Needs
  subsystems in STEP_END input mode (their integrators are implicit in the input at the
  step end), so the converged iteration is a stable monolithic implicit scheme.
* :class:`LoopSolve` — with outputs depending directly on inputs (SAMPLE mode), solve the
  algebraic loop at the communication point by setting inputs and reading outputs, then
  step each subsystem once.  No rollback.

Both use the same interface update and convergence measure; the ordering decides what
the interface unknown is (Gauss–Seidel: P; Jacobi: P and u_rail).
"""
from __future__ import annotations

import copy
import logging
import math
from abc import ABC, abstractmethod
from typing import Any
from dataclasses import dataclass, field

import numpy as np

from ...errors import ConvergenceError
from ..subsystem import Subsystem
from .config import CouplingConfig, CouplingMode, OnNonConvergence, Ordering, UpdateKind
from .convergence import ConvergenceMeasure
from .predictors import make_predictor
from .safeguards import Bracketed, Safeguarded
from .updates import IQNILS, Aitken, ConstantRelaxation, FixedPoint, InterfaceUpdate

log = logging.getLogger(__name__)


@dataclass
class StepStats:
    iterations: int
    converged: bool
    residuals: list[float] = field(default_factory=list)


def make_update(config: CouplingConfig, n_contacts: int = 1) -> InterfaceUpdate:
    """The interface update named by the configuration, safeguarded for the Gauss–Seidel
    loop unless ``config.bracket`` is off (never for the plain fixed point, which is there
    to show what the unaccelerated iteration does): by the bracket for one contact, by
    :class:`~.safeguards.Safeguarded` for several."""
    update = _make_update(config)
    if config.bracket and config.ordering is Ordering.GAUSS_SEIDEL and config.update is not UpdateKind.FIXED_POINT:
        return Bracketed(update) if n_contacts == 1 else Safeguarded(update)
    return update


def _make_update(config: CouplingConfig) -> InterfaceUpdate:
    kind = config.update
    if kind is UpdateKind.FIXED_POINT:
        return FixedPoint()
    if kind is UpdateKind.RELAXATION:
        return ConstantRelaxation(config.omega)
    if kind is UpdateKind.AITKEN:
        return Aitken(omega0=config.omega)
    return IQNILS(reuse=config.reuse, omega0=config.omega)


class CouplingScheme(ABC):
    """Couples a track (inputs P, outputs u_rail) with a vehicle (inputs u_rail, outputs P),
    one of each per contact: the vehicle's ``input_names`` are the track's rail outputs, the
    track's ``input_names`` the vehicle's force outputs."""

    def __init__(
        self,
        track: Subsystem,
        vehicle: Subsystem,
        config: CouplingConfig,
        P_scale: float,
        u_scale: float,
    ) -> None:
        self.track, self.vehicle, self.config = track, vehicle, config
        self._P_names, self._u_names = tuple(track.input_names), tuple(vehicle.input_names)
        n = len(self._P_names)
        if len(self._u_names) != n:
            raise ValueError(f"the track has {n} contact input(s), the vehicle {len(self._u_names)}")
        self.update = make_update(config, n)
        self._observes = callable(getattr(self.update, "observe", None))
        self._jacobi = config.ordering is Ordering.JACOBI
        self._scale = np.array([P_scale] * n + [u_scale] * n if self._jacobi else [P_scale] * n)
        atol = (config.atol_P,) * n + (config.atol_u,) * n if self._jacobi else (config.atol_P,) * n
        self.measure = ConvergenceMeasure(config.rtol, atol)
        self.predictor = make_predictor(config.extrapolation, self._scale.size, n)  # each step's first guess

    # -- the fixed point x -> F(x) -----------------------------------------------
    def _exchange(self, x: np.ndarray, step: tuple[float, float] | None) -> np.ndarray:
        """Feed the guess x, optionally step both subsystems, return F(x)."""
        tr, ve = self.track, self.vehicle
        if self._jacobi:
            n = len(self._P_names)
            tr.set_inputs(x[:n])
            ve.set_inputs(x[n:])
            if step is not None:
                tr.do_step(*step)
                ve.do_step(*step)
            u = tr.get_outputs(self._u_names)
            P = ve.get_outputs(self._P_names)
            return np.array([*P, *u])
        tr.set_inputs(x)
        if step is not None:
            tr.do_step(*step)
        u = tr.get_outputs(self._u_names)
        if self._observes:  # the safeguard of several contacts learns the track's response
            self.update.observe(x, np.asarray(u, dtype=float))
        ve.set_inputs(u)
        if step is not None:
            ve.do_step(*step)
        return np.array(ve.get_outputs(self._P_names))

    def _predict(self) -> np.ndarray:
        return self.predictor.predict()

    def _solve(self, t: float, evaluate) -> StepStats:
        """Iterate x <- update(x, F(x)) until the measure says converged."""
        cfg, scale = self.config, self._scale
        measure, update = self.measure.measure, self.update.update
        self.update.begin_step()
        x = self._predict()
        residuals: list[float] = []
        for k in range(1, cfg.max_iterations + 1):
            x_t = evaluate(x, k)
            res, ok = measure(x, x_t)
            residuals.append(res)
            if ok:
                self._remember(x)
                return StepStats(k, True, residuals)
            if not (math.isfinite(x_t[0]) if x_t.size == 1 else np.isfinite(x_t).all()):
                break
            # scaling matters only between quantities of different units (Jacobi): every
            # update is invariant to a common scale of interface values of one unit
            x = update(x / scale, x_t / scale) * scale if self._jacobi else update(x, x_t)
        if cfg.on_nonconvergence is OnNonConvergence.ERROR:
            raise ConvergenceError(t, len(residuals), residuals)
        log.warning("coupling step at t = %.6g s not converged after %d iterations", t, len(residuals))
        self._remember(x)
        return StepStats(len(residuals), False, residuals)

    def memory(self) -> Any:
        """What the scheme carries from step to step (accepted interface values for the
        prediction, the update's secant data), as a deep copy: with both subsystems'
        states it is everything needed to repeat a step exactly."""
        return copy.deepcopy((self.predictor, self.update))

    def restore_memory(self, memory: Any) -> None:
        """Go back to a :meth:`memory` snapshot (it stays reusable)."""
        self.predictor, self.update = copy.deepcopy(memory)

    def _remember(self, x: np.ndarray) -> None:
        self.predictor.remember(x)

    def initialize(self, t0: float) -> StepStats:
        """Solve the loop at the start time (before the first step), then start both."""
        stats = self._solve(t0, lambda x, k: self._exchange(x, None))
        self.track.start()
        self.vehicle.start()
        return stats

    @abstractmethod
    def advance(self, t: float, h: float) -> StepStats:
        """Move both subsystems from t to t + h with converged interface values."""


class StepIteration(CouplingScheme):
    """Iterate each step with rollback (subsystems in STEP_END input mode)."""

    def advance(self, t: float, h: float) -> StepStats:
        tr, ve = self.track, self.vehicle
        saved = (tr.get_state(), ve.get_state())

        def evaluate(x: np.ndarray, k: int) -> np.ndarray:
            if k > 1:
                tr.set_state(saved[0])
                ve.set_state(saved[1])
            return self._exchange(x, (t, h))

        try:
            return self._solve(t + h, evaluate)
        finally:
            tr.free_state(saved[0])
            ve.free_state(saved[1])


class LoopSolve(CouplingScheme):
    """Step once, then solve the algebraic loop at the new communication point
    (subsystems in SAMPLE input mode, outputs depending directly on inputs)."""

    def advance(self, t: float, h: float) -> StepStats:
        self.track.do_step(t, h)
        self.vehicle.do_step(t, h)
        return self._solve(t + h, lambda x, k: self._exchange(x, None))


def make_scheme(
    track: Subsystem, vehicle: Subsystem, config: CouplingConfig, P_scale: float, u_scale: float
) -> CouplingScheme:
    """The scheme named by ``config.mode``."""
    cls = StepIteration if config.mode is CouplingMode.ITERATE else LoopSolve
    return cls(track, vehicle, config, P_scale, u_scale)
