"""Coupling configuration: choices as Enums, validated at construction."""
from __future__ import annotations

import math
from dataclasses import dataclass
from ...choices import Choice, parse_choice


class CouplingMode(Choice):
    ITERATE = "iterate"  # step iteration with rollback (the paper's Fig. 3, per step)
    LOOP_SOLVE = "loop-solve"  # solve the algebraic loop at the communication point


class Ordering(Choice):
    GAUSS_SEIDEL = "gauss-seidel"  # track, then vehicle with the track's fresh output
    JACOBI = "jacobi"  # both with the previous guesses


class UpdateKind(Choice):
    FIXED_POINT = "fixed-point"
    RELAXATION = "relaxation"
    AITKEN = "aitken"
    IQN_ILS = "iqn-ils"


class OnNonConvergence(Choice):
    ERROR = "error"  # raise ConvergenceError (default)
    WARN = "warn"  # log a warning, flag the step in the output, go on


@dataclass(frozen=True)
class CouplingConfig:
    """How the master couples track and vehicle.

    rtol    relative tolerance on the interface values (-)
    atol_P  absolute tolerance on the contact force [N] (the paper's eps)
    atol_u  absolute tolerance on the rail displacement [m] (Jacobi only)
    omega   relaxation factor: constant (relaxation) or initial (aitken, iqn-ils)
    reuse   steps whose secant information IQN-ILS reuses
    extrapolation  order (0, 1, 2) of the predictor for each step's first guess
    bracket  safeguard the Gauss–Seidel update by the bracket each evaluation gives when
             the loop is monotone (true for the package's track and vehicle models)
    """

    mode: CouplingMode = CouplingMode.LOOP_SOLVE
    ordering: Ordering = Ordering.GAUSS_SEIDEL
    update: UpdateKind = UpdateKind.IQN_ILS
    rtol: float = 1e-10
    atol_P: float = 1e-6
    atol_u: float = 1e-16
    max_iterations: int = 50
    omega: float = 0.01
    reuse: int = 4
    extrapolation: int = 2
    on_nonconvergence: OnNonConvergence = OnNonConvergence.ERROR
    bracket: bool = True

    def __post_init__(self) -> None:
        for name, enum_type in (
            ("mode", CouplingMode),
            ("ordering", Ordering),
            ("update", UpdateKind),
            ("on_nonconvergence", OnNonConvergence),
        ):
            object.__setattr__(self, name, parse_choice(enum_type, name, getattr(self, name)))
        for name, unit, low in (("rtol", "", ">= 0"), ("atol_P", " N", "> 0"), ("atol_u", " m", "> 0")):
            x = getattr(self, name)
            ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            if not ok or x < 0 or (x == 0 and low == "> 0"):
                # absolute tolerances must be > 0: P = 0 (loss of contact, start from rest)
                # leaves a relative test alone with nothing to compare against
                raise ValueError(f"`{name}` must be a finite number {low}{unit}, got {x!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ValueError(f"`max_iterations` must be an integer >= 1, got {self.max_iterations!r}")
        if not (isinstance(self.omega, (int, float)) and 0 < self.omega <= 1):
            raise ValueError(f"`omega` must be in (0, 1], got {self.omega!r}")
        if not (isinstance(self.reuse, int) and self.reuse >= 0):
            raise ValueError(f"`reuse` must be an integer >= 0 steps, got {self.reuse!r}")
        if self.update is UpdateKind.AITKEN and self.ordering is Ordering.JACOBI:
            # The Jacobi loop's iteration matrix [[0, -dP/du], [du/dP, 0]] has eigenvalues
            # +-i sqrt(gain): no real relaxation factor contracts it usefully.
            raise ValueError(
                '`update` = "aitken" needs `ordering` = "gauss-seidel"; use "iqn-ils" with "jacobi"'
            )
        if not isinstance(self.bracket, bool):
            raise ValueError(f"`bracket` must be true or false, got {self.bracket!r}")
        if self.extrapolation not in (0, 1, 2):
            raise ValueError(f"`extrapolation` must be 0, 1 or 2, got {self.extrapolation!r}")
