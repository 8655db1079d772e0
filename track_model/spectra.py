"""Vertical track-profile spectra S(Omega) [m^2/(rad/m)] of the angular wavenumber Omega [rad/m].

Convention used here (and by :mod:`track_model.random_irregularity`)
--------------------------------------------------------------------
* one-sided: defined for Omega >= 0 only;
* per rad/m: Omega = 2 pi / lambda is the angular wavenumber, lambda the wavelength [m];
* variance: sigma^2 = integral over the band of S(Omega) dOmega  [m^2]
  (:meth:`variance` evaluates it in closed form, by partial fractions).

A harmonic sum z(x) = sum_j a_j cos(Omega_j x + phi_j) has this spectrum when
a_j = sqrt(2 S(Omega_j) dOmega_j), since each term carries a_j^2 / 2 of variance.

Other conventions found in codes and papers, for the same profile:

==========================================  ===============================================
convention                                   relation to S here
==========================================  ===============================================
two-sided in Omega (-inf..inf)               S_2(Omega) = S(Omega) / 2
one-sided per cycle/m, n = Omega / 2 pi      S_n(n) = 2 pi S(Omega)   (sigma^2 = int S_n dn)
two-sided per cycle/m                        pi S(Omega)
FRA written "2 pi A_v Omega_c^2 / (...)"     8 pi S(Omega)  (= 2 pi [per cycle/m] x 1/k [k = 0.25])
==========================================  ===============================================

A code using a two-sided S_2 must take a_j = 2 sqrt(S_2 dOmega); a_j = sqrt(S dOmega) with the
one-sided S halves the variance.  Whatever the printed form, the test that pins it is the
variance of a long realisation over the band against the integral of S over the band.

Sources
-------
* US FRA track classes 1-6 (class 6 is the best track): Hamid, A. & Yang, T.-L. (1981),
  "Analytical description of track-geometry variations", Transportation Research Record 838,
  19-26; as used in Garg, V.K. & Dukkipati, R.V. (1984), *Dynamics of Railway Vehicle Systems*,
  Academic Press:  S = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)), k = 0.25,
  Omega_c = 0.8245 rad/m, A_v in cm^2 rad/m (here converted to m^2 rad/m).
* ORE B176 ("German") low and high interference spectra: ORE B176, Report No. 1 (1989),
  Office for Research and Experiments of the UIC, Utrecht; in the form used e.g. by Zhai,
  *Vehicle-Track Coupled Dynamics* (2020):  S = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)
  (Omega^2 + Omega_c^2)), Omega_c = 0.8246 rad/m, Omega_r = 0.0206 rad/m.  It is taken here,
  as there, as one-sided per rad/m.

Accuracy of the closed forms: each partial fraction is integrated with
atan(b) - atan(a) = atan((b - a) / (1 + a b)), so no term cancels; the remaining difference of
the two fractions loses about log10(Omega_lo^2 / Omega_c^2) digits, i.e. none below
Omega ~ 1 rad/m and about 4 digits at Omega = 60 rad/m (lambda = 0.1 m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Protocol

import numpy as np
from numpy.typing import ArrayLike

from .params import check_positive

#: FRA constants (Hamid & Yang 1981): k is dimensionless, Omega_c in rad/m.
FRA_K = 0.25
FRA_OMEGA_C = 0.8245
#: FRA roughness coefficients A_v [cm^2 rad/m] for classes 1..6 (class 6 is the smoothest).
FRA_AV_CM2 = (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)
_CM2 = 1e-4  # cm^2 -> m^2

#: ORE B176 constants [rad/m] and roughness A_v [m rad] for low and high interference.
ORE_OMEGA_C = 0.8246
ORE_OMEGA_R = 0.0206
ORE_AV = MappingProxyType({"low": 4.032e-7, "high": 1.080e-6})


class ProfileSpectrum(Protocol):
    """A one-sided vertical profile spectrum S(Omega) [m^2/(rad/m)], Omega in rad/m."""

    name: str

    def density(self, omega: ArrayLike) -> np.ndarray: ...

    def variance(self, omega_lo: float, omega_hi: float) -> float: ...


def _omega_array(omega: ArrayLike, allow_zero: bool) -> np.ndarray:
    w = np.asarray(omega, dtype=float)
    bad = ~np.isfinite(w) | (w < 0) | ((w == 0) & (not allow_zero))
    if np.any(bad):
        rng = ">= 0" if allow_zero else "> 0"
        first = w[bad].flat[0]
        raise ValueError(f"`Omega` must be finite and {rng} rad/m, got {first!r}")
    return w


def _check_band(omega_lo: float, omega_hi: float, allow_zero: bool) -> tuple[float, float]:
    lo = check_positive("Omega_lo", omega_lo, "rad/m", allow_zero=allow_zero)
    try:
        hi = float(omega_hi)
    except (TypeError, ValueError):
        raise ValueError(f"`Omega_hi` must be a number in rad/m, got {omega_hi!r}") from None
    if not hi > lo:  # also rejects NaN; +inf is allowed (the whole tail)
        raise ValueError(f"`Omega_hi` must be > Omega_lo = {lo} rad/m, got {omega_hi!r}")
    return lo, hi


def _datan(c: float, lo: float, hi: float) -> float:
    """integral_lo^hi dOmega / (Omega^2 + c^2) = (atan(hi/c) - atan(lo/c)) / c, without
    cancellation; c = 0 gives 1/lo - 1/hi.  hi may be +inf."""
    if c == 0.0:
        return (1.0 / lo - 1.0 / hi) if math.isfinite(hi) else 1.0 / lo
    if not math.isfinite(hi):
        return math.atan2(c, lo) / c  # atan(inf) - atan(lo/c) = atan(c/lo)
    return math.atan(c * (hi - lo) / (c * c + lo * hi)) / c


@dataclass(frozen=True)
class FraSpectrum:
    """US FRA profile spectrum S = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)) [m^2/(rad/m)].

    A_v      roughness coefficient [m^2 rad/m] (> 0)
    Omega_c  critical wavenumber [rad/m] (> 0)
    k        dimensionless factor (> 0), 0.25 in Hamid & Yang (1981)
    """

    A_v: float
    Omega_c: float = FRA_OMEGA_C
    k: float = FRA_K
    name: str = "fra"

    def __post_init__(self) -> None:
        object.__setattr__(self, "A_v", check_positive("A_v", self.A_v, "m^2 rad/m"))
        object.__setattr__(self, "Omega_c", check_positive("Omega_c", self.Omega_c, "rad/m"))
        object.__setattr__(self, "k", check_positive("k", self.k, "(dimensionless)"))

    def density(self, omega: ArrayLike) -> np.ndarray:
        """S(Omega) [m^2/(rad/m)] for Omega > 0 [rad/m] (it diverges as Omega^-2 at 0)."""
        w = _omega_array(omega, allow_zero=False)
        w2, oc2 = w * w, self.Omega_c * self.Omega_c  # products, not pow(): exact-order ops
        return self.k * self.A_v * oc2 / (w2 * (w2 + oc2))

    def variance(self, omega_lo: float, omega_hi: float) -> float:
        """integral_lo^hi S dOmega [m^2], 0 < lo < hi <= inf [rad/m]; closed form from
        Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)) = 1/Omega^2 - 1/(Omega^2 + Omega_c^2)."""
        lo, hi = _check_band(omega_lo, omega_hi, allow_zero=False)
        return self.k * self.A_v * (_datan(0.0, lo, hi) - _datan(self.Omega_c, lo, hi))


@dataclass(frozen=True)
class OreSpectrum:
    """ORE B176 profile spectrum S = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)).

    A_v      roughness coefficient [m rad] (> 0)
    Omega_c  critical wavenumber [rad/m] (> Omega_r)
    Omega_r  low cut-off wavenumber [rad/m] (> 0)
    """

    A_v: float
    Omega_c: float = ORE_OMEGA_C
    Omega_r: float = ORE_OMEGA_R
    name: str = "ore"

    def __post_init__(self) -> None:
        object.__setattr__(self, "A_v", check_positive("A_v", self.A_v, "m rad"))
        object.__setattr__(self, "Omega_r", check_positive("Omega_r", self.Omega_r, "rad/m"))
        oc = check_positive("Omega_c", self.Omega_c, "rad/m")
        if not oc > self.Omega_r:
            raise ValueError(f"`Omega_c` must be > Omega_r = {self.Omega_r} rad/m, got {self.Omega_c!r}")
        object.__setattr__(self, "Omega_c", oc)

    def density(self, omega: ArrayLike) -> np.ndarray:
        """S(Omega) [m^2/(rad/m)] for Omega >= 0 [rad/m]."""
        w = _omega_array(omega, allow_zero=True)
        w2, oc2, or2 = w * w, self.Omega_c * self.Omega_c, self.Omega_r * self.Omega_r
        return self.A_v * oc2 / ((w2 + or2) * (w2 + oc2))

    def variance(self, omega_lo: float, omega_hi: float) -> float:
        """integral_lo^hi S dOmega [m^2], 0 <= lo < hi <= inf [rad/m]; closed form from
        1/((W + a^2)(W + b^2)) = (1/(W + a^2) - 1/(W + b^2)) / (b^2 - a^2), W = Omega^2."""
        lo, hi = _check_band(omega_lo, omega_hi, allow_zero=True)
        a, b = self.Omega_r, self.Omega_c
        scale = self.A_v * b * b / ((b - a) * (b + a))
        return scale * (_datan(a, lo, hi) - _datan(b, lo, hi))


def fra_spectrum(track_class: int) -> FraSpectrum:
    """The US FRA spectrum of track class 1..6 (6 is the smoothest), Hamid & Yang (1981)."""
    if isinstance(track_class, bool) or not isinstance(track_class, (int, np.integer)) or not (
        1 <= track_class <= len(FRA_AV_CM2)
    ):
        raise ValueError(f"`track_class` must be an integer 1..6 (FRA class), got {track_class!r}")
    return FraSpectrum(A_v=FRA_AV_CM2[int(track_class) - 1] * _CM2, name=f"fra-{int(track_class)}")


def ore_spectrum(level: str) -> OreSpectrum:
    """The ORE B176 spectrum for ``level`` "low" or "high" interference."""
    if level not in ORE_AV:
        raise ValueError(f"`level` must be one of {', '.join(ORE_AV)} (ORE B176), got {level!r}")
    return OreSpectrum(A_v=ORE_AV[level], name=f"ore-{level}")


#: The named spectra: "fra-1" ... "fra-6", "ore-low", "ore-high".
SPECTRA: Mapping[str, ProfileSpectrum] = MappingProxyType(
    {
        **{f"fra-{c}": fra_spectrum(c) for c in range(1, len(FRA_AV_CM2) + 1)},
        **{f"ore-{lvl}": ore_spectrum(lvl) for lvl in ORE_AV},
    }
)


def get_spectrum(name: str) -> ProfileSpectrum:
    """The spectrum registered under ``name`` (see :data:`SPECTRA`); ValueError lists the names."""
    try:
        return SPECTRA[name]
    except (KeyError, TypeError):
        raise ValueError(f"`spectrum` must be one of {', '.join(SPECTRA)}, got {name!r}") from None
