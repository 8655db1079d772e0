"""Rail irregularities z(x) [m], positive downward like the deflections (paper Eq. 17–18)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from .params import check_positive


class Irregularity(Protocol):
    """A rail-head profile z(x) [m] at position x [m] along the rail."""

    def __call__(self, x: float) -> float: ...


@dataclass(frozen=True)
class NoIrregularity:
    """A perfectly smooth rail, z = 0."""

    def __call__(self, x: float) -> float:
        return 0.0


@dataclass(frozen=True)
class Corrugation:
    """The paper's corrugation, Eq. 18 as printed, with the wavelength made explicit:

        z(x) = -(e/2) (1 - cos(2 pi x / wavelength))   for x_z1 <= x <= x_z2, else 0.

    With x = v t and wavelength = 1 m this is exactly Eq. 18.  Since z <= 0 and z is
    positive downward, the printed form *raises* the rail surface by up to e.

    e           depth [m] (>= 0)
    x_z1, x_z2  start and end positions [m], x_z1 <= x_z2
    wavelength  [m] (> 0); the printed equation implies 1 m
    """

    e: float = 0.35e-3
    x_z1: float = 20.0
    x_z2: float = 40.0
    wavelength: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "e", check_positive("e", self.e, "m", allow_zero=True))
        object.__setattr__(self, "wavelength", check_positive("wavelength", self.wavelength, "m"))
        for name in ("x_z1", "x_z2"):
            x = float(getattr(self, name))
            if not math.isfinite(x):
                raise ValueError(f"`{name}` must be a finite position in m, got {x!r}")
            object.__setattr__(self, name, x)
        if self.x_z2 < self.x_z1:
            raise ValueError(
                f"`x_z2` must be >= x_z1 = {self.x_z1} m, got {self.x_z2!r}"
            )

    def __call__(self, x: float) -> float:
        if x < self.x_z1 or x > self.x_z2 or self.e == 0.0:
            return 0.0
        return -0.5 * self.e * (1.0 - math.cos(2.0 * math.pi * x / self.wavelength))


@dataclass(frozen=True)
class ProfileIrregularity:
    """A measured profile: samples (x_i, z_i) linearly interpolated, zero outside."""

    x: tuple[float, ...]
    z: tuple[float, ...]

    def __post_init__(self) -> None:
        xs = np.asarray(self.x, dtype=float)
        zs = np.asarray(self.z, dtype=float)
        if xs.ndim != 1 or xs.shape != zs.shape or xs.size < 2:
            raise ValueError("`profile_file` must hold at least two (x, z) rows")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(zs))):
            raise ValueError("`profile_file` values must be finite numbers (x in m, z in m)")
        if np.any(np.diff(xs) <= 0):
            raise ValueError("`profile_file` x values must be strictly increasing (m)")

    def __call__(self, x: float) -> float:
        xs, zs = self.x, self.z
        if x < xs[0] or x > xs[-1]:
            return 0.0
        return float(np.interp(x, xs, zs))


def read_profile_csv(path: str | Path) -> ProfileIrregularity:
    """Read a CSV of (x [m], z [m]) rows; a non-numeric first line is taken as a header."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"`profile_file` must name an existing CSV file of (x, z) rows, got {str(path)!r}")
    rows: list[tuple[float, float]] = []
    for lineno, line in enumerate(p.read_text().splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = [s.strip() for s in text.replace(";", ",").split(",")]
        try:
            if len(parts) != 2:
                raise ValueError
            rows.append((float(parts[0]), float(parts[1])))
        except ValueError:
            if not rows and lineno == 1:
                continue  # header line
            raise ValueError(
                f"`profile_file` {p.name} line {lineno}: expected two numbers 'x, z' in m, got {text!r}"
            ) from None
    xs, zs = zip(*rows) if rows else ((), ())
    return ProfileIrregularity(tuple(xs), tuple(zs))
