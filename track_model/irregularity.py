"""Rail irregularities z(x) [m], positive downward like the deflections (paper Eq. 17–18)."""
from __future__ import annotations

import math
from dataclasses import dataclass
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
    """A measured profile: samples x_i [m] (increasing), z_i [m] linearly interpolated, zero
    outside.  Reading one from a file is the model layer's job (wheelrail.model.profile_file)."""

    x: tuple[float, ...]
    z: tuple[float, ...]

    def __post_init__(self) -> None:
        xs = np.asarray(self.x, dtype=float)
        zs = np.asarray(self.z, dtype=float)
        if xs.ndim != 1 or xs.shape != zs.shape or xs.size < 2:
            raise ValueError(f"`x` and `z` must hold the same number (>= 2) of samples, got {xs.size} and {zs.size}")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(zs))):
            raise ValueError("`x` and `z` must be finite numbers in m")
        if np.any(np.diff(xs) <= 0):
            raise ValueError("`x` must be strictly increasing (m)")

    def __call__(self, x: float) -> float:
        xs, zs = self.x, self.z
        if x < xs[0] or x > xs[-1]:
            return 0.0
        return float(np.interp(x, xs, zs))


@dataclass(frozen=True)
class SumIrregularity:
    """Several profiles on one rail, summed: z(x) = sum_k parts[k](x) [m] (e.g. the corrugation
    or a measured profile plus a random realisation of a track spectrum)."""

    parts: tuple

    def __post_init__(self) -> None:
        if not self.parts or not all(callable(p) for p in self.parts):
            raise ValueError(f"`parts` must be one or more irregularities z(x), got {self.parts!r}")
        object.__setattr__(self, "parts", tuple(self.parts))

    def __call__(self, x: float) -> float:
        total = 0.0
        for part in self.parts:
            total += part(x)
        return total


@dataclass(frozen=True)
class RampedIrregularity:
    """``inner`` faded in over [x_start, x_start + length] by a raised cosine, zero before:
    z(x) = w(x) inner(x), w = (1 - cos(pi (x - x_start)/length))/2 on the ramp, 1 after.  A random
    profile starts the run on a level rail this way (a wheel starting at rest on a rail raised
    by millimetres would start millimetres deep in the Hertz contact)."""

    inner: Irregularity
    length: float
    x_start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", check_positive("length", self.length, "m"))
        if not math.isfinite(float(self.x_start)):
            raise ValueError(f"`x_start` must be a finite position in m, got {self.x_start!r}")

    def __call__(self, x: float) -> float:
        s = x - self.x_start
        if s <= 0.0:
            return 0.0
        if s >= self.length:
            return self.inner(x)
        return 0.5 * (1.0 - math.cos(math.pi * s / self.length)) * self.inner(x)
