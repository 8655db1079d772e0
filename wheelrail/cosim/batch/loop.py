"""The scalar coupling loop of B cases in lockstep: :meth:`CouplingScheme._solve
<wheelrail.cosim.coupling.schemes.CouplingScheme._solve>` per case, vectorised.

Each case starts from its own predictor (extrapolation of its accepted values), iterates
x <- update(x, F(x)) with its own update state, and stops when its own residual meets its
own tolerances; converged cases are masked out of the next evaluation.  A case that does
not converge within its ``max_iterations`` (or whose image is not finite) is flagged and
goes on (``on_nonconvergence = "warn"``) or fails at that time (``"error"``): it leaves the
batch, and the others never notice.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..coupling.config import CouplingConfig, CouplingMode, OnNonConvergence, Ordering, UpdateKind
from ..coupling.convergence import residual_ratio
from .device import to_host
from .updates import BatchAitken, BatchBracketed, BatchFixedPoint, BatchIQNILS, BatchRelaxation, BatchUpdate

#: F(x) for the cases ``idx``: evaluate(x, idx) -> x_tilde.
Evaluate = Callable[[Any, Any], Any]
ALL = slice(None)


@dataclass(frozen=True)
class BatchConfig:
    """The coupling configurations of B cases as arrays (each case its own tolerances,
    iteration limit, relaxation factor, predictor order, reuse, bracket and stopping
    policy); the update kind is one for the batch."""

    update: UpdateKind
    rtol: np.ndarray
    atol: np.ndarray
    max_iterations: np.ndarray
    omega: np.ndarray
    reuse: np.ndarray
    extrapolation: np.ndarray
    warn: np.ndarray
    bracket: np.ndarray

    @classmethod
    def of(cls, configs: Sequence[CouplingConfig]) -> "BatchConfig":
        kinds = {c.update for c in configs}
        if len(kinds) != 1:
            raise ValueError(f"a batch needs one `update` kind, got {sorted(k.value for k in kinds)}")
        if any(c.ordering is not Ordering.GAUSS_SEIDEL for c in configs):
            raise ValueError('a batch couples in the Gauss-Seidel order: `ordering` must be "gauss-seidel"')
        if any(c.mode not in (CouplingMode.LOOP_SOLVE, CouplingMode.ITERATE) for c in configs):
            raise ValueError("unknown coupling `mode`")
        arr = np.array
        kind = kinds.pop()
        return cls(
            kind, arr([c.rtol for c in configs], float), arr([c.atol_P for c in configs], float),
            arr([c.max_iterations for c in configs], np.int64), arr([c.omega for c in configs], float),
            arr([c.reuse for c in configs], np.int64), arr([c.extrapolation for c in configs], np.int64),
            arr([c.on_nonconvergence is OnNonConvergence.WARN for c in configs], bool),
            arr([c.bracket and kind is not UpdateKind.FIXED_POINT for c in configs], bool),
        )

    @property
    def B(self) -> int:
        return self.rtol.size


def make_batch_update(config: BatchConfig, xp: Any = np) -> BatchUpdate:
    """:func:`~wheelrail.cosim.coupling.schemes.make_update` for B cases (one contact each)."""
    B, kind = config.B, config.update
    if kind is UpdateKind.FIXED_POINT:
        return BatchFixedPoint(B, xp)
    if kind is UpdateKind.RELAXATION:
        inner: BatchUpdate = BatchRelaxation(B, config.omega, xp)
    elif kind is UpdateKind.AITKEN:
        inner = BatchAitken(B, config.omega, xp=xp)
    else:
        inner = BatchIQNILS(B, config.omega, config.reuse, xp)
    return BatchBracketed(inner, config.bracket) if config.bracket.any() else inner


@dataclass
class StepOutcome:
    """One solve: per case the iterations and whether it converged; ``failed`` the cases
    that stopped the run here (error policy), with their residual histories."""

    iterations: Any
    converged: Any
    failed: list[tuple[int, list[float]]] = field(default_factory=list)


class BatchLoop:
    """The per-case loop solve of B cases: predictor, update, convergence measure."""

    def __init__(self, config: BatchConfig, xp: Any = np) -> None:
        self.config, self.xp = config, xp
        c = config
        self.rtol, self.atol = xp.asarray(c.rtol), xp.asarray(c.atol)
        self.max_it = xp.asarray(c.max_iterations)
        self.order, self.warn = xp.asarray(c.extrapolation), xp.asarray(c.warn)
        self.max_global = int(c.max_iterations.max())
        self.update = make_batch_update(c, xp)
        B = c.B
        self.hist = xp.zeros((3, B))  # accepted values, newest first
        self.n_hist = xp.zeros(B, dtype=np.int64)

    def predict(self, idx: Any) -> Any:
        """Each case's first guess (CouplingScheme._predict): order 2, 1 or 0 extrapolation
        of its accepted values as far as it has them; 0 before the first."""
        xp = self.xp
        h1, h2, h3 = self.hist[0][idx], self.hist[1][idx], self.hist[2][idx]
        n, order = self.n_hist[idx], self.order[idx]
        x = xp.where(n >= 1, h1, 0.0)
        x = xp.where((order >= 1) & (n >= 2), 2.0 * h1 - h2, x)
        return xp.where((order >= 2) & (n >= 3), 3.0 * (h1 - h2) + h3, x)

    def remember(self, idx: Any, x: Any) -> None:
        self.hist[2][idx] = self.hist[1][idx]
        self.hist[1][idx] = self.hist[0][idx]
        self.hist[0][idx] = x
        self.n_hist[idx] = self.xp.minimum(self.n_hist[idx] + 1, 3)

    def solve(self, evaluate: Evaluate, alive: Any) -> StepOutcome:
        """Iterate every case of ``alive`` (index array or ALL) until its own residual meets
        its tolerances; record its accepted value for the next predictor."""
        xp = self.xp
        B = self.config.B
        iterations = xp.zeros(B, dtype=np.int64)
        converged = xp.zeros(B, dtype=bool)
        self.update.begin_step(alive)
        idx = alive
        x = self.predict(idx)
        residuals = []  # per iteration: (cases, ratios)
        failed: list[tuple[int, list[float]]] = []
        with np.errstate(all="ignore"):
            for k in range(1, self.max_global + 1):
                x_t = evaluate(x, idx)
                ratio = residual_ratio(x, x_t, self.atol[idx], self.rtol[idx])
                residuals.append((idx, ratio))
                iterations[idx] = k
                ok = ratio <= 1.0
                if bool(ok.any()):
                    done = _take(xp, idx, ok)
                    converged[done] = True
                    self.remember(done, x[ok])
                if bool(ok.all()):
                    break
                finite = xp.isfinite(x_t)
                bad = ~ok & ~finite  # the scalar loop stops before updating
                if bool(bad.any()):
                    failed += self._stop(_take(xp, idx, bad), x[bad], residuals)
                upd = ~ok & finite
                if not bool(upd.any()):
                    break
                idx = _take(xp, idx, upd)
                x_u = self.update.update(idx, x[upd], x_t[upd])
                go = self.max_it[idx] > k
                if not bool(go.all()):  # out of iterations: the updated guess is what it keeps
                    failed += self._stop(idx[~go], x_u[~go], residuals)
                    if not bool(go.any()):
                        break
                    idx, x_u = idx[go], x_u[go]
                x = x_u
        return StepOutcome(iterations, converged, failed)

    def _stop(self, cases: Any, x: Any, residuals: list) -> list[tuple[int, list[float]]]:
        """Cases that end this solve unconverged: "warn" ones keep ``x`` for the predictor
        and go on; the others fail here (returned with their residual histories)."""
        warn = self.warn[cases]
        if bool(warn.any()):
            self.remember(cases[warn], x[warn])
        return self._failures(cases[~warn], residuals) if not bool(warn.all()) else []

    def _failures(self, cases: Any, residuals: list) -> list[tuple[int, list[float]]]:
        out = []
        for case in np.asarray(to_host(self.xp, cases)).tolist():
            hist = []
            for idx, ratio in residuals:
                pos = _position(self.xp, idx, case)
                if pos is not None:
                    hist.append(float(ratio[pos]))
            out.append((case, hist))
        return out


def _take(xp: Any, idx: Any, mask: Any) -> Any:
    """The case indices of ``idx`` (index array or ALL) where ``mask`` holds."""
    if isinstance(idx, slice):
        return xp.nonzero(mask)[0]
    return idx[mask]


def _position(xp: Any, idx: Any, case: int) -> int | None:
    """Where case ``case`` sits in ``idx`` (None if it is not there)."""
    if isinstance(idx, slice):
        return case
    hit = np.nonzero(np.asarray(to_host(xp, idx)) == case)[0]
    return int(hit[0]) if hit.size else None
