"""A random rail profile z(x) [m] from a profile spectrum, reproducible bit for bit from a seed.

Harmonic superposition with random phases (the usual way of turning a track spectrum into a
profile, e.g. with the FRA spectra of Hamid & Yang 1981 or Garg & Dukkipati 1984):

    z(x) = sum_j a_j cos(Omega_j x + phi_j),   a_j = sqrt(2 S(Omega_j) dOmega_j),

with S one-sided per rad/m (:mod:`track_model.spectra`), so that the mean square of z over a
long stretch is sum_j a_j^2 / 2, which approximates integral_band S dOmega.  z is positive
downward like the deflections (Eq. 17); the profile is zero-mean, so the sign only matters
when it is combined with a deterministic defect.

Wavenumbers: stratified in octaves.  The band [2 pi/lambda_max, 2 pi/lambda_min] is split
into octaves starting at 2 pi/lambda_max, each cut into ``per_octave`` bins of equal width
(the last octave is cut at 2 pi/lambda_min), and one wavenumber is drawn uniformly inside each
bin.  Octave-proportional bins give the steep (Omega^-2 ... Omega^-4) spectra, whose variance
sits in the longest waves, as many lines per octave at the long end as at the short end, where
equal linear spacing would leave a handful.  The random position inside the bin makes
E[S(Omega_j) dOmega_j] = integral_bin S dOmega exactly (no midpoint bias), and the lines have
no common period, so the profile does not repeat over any simulated length (equally spaced
lines repeat exactly every 2 pi/dOmega).

Reproducibility: the same (spectrum, seed, band, per_octave) gives the same profile bit for
bit on any IEEE-754 machine and in any process.  Only integer operations (PCG64 seeded through
SeedSequence, raw 64-bit outputs turned into doubles by an exact shift and scale: NumPy's
random compatibility policy gives the bit generators stronger version-to-version stream
guarantees than the Generator methods) and correctly rounded
elementwise +, -, *, /, sqrt and rint are used.  In particular no libm or SIMD cos/exp/log
(NumPy's results for these differ between CPUs, e.g. with and without AVX-512) and no matrix
product (BLAS): the cosine is computed from the phase in turns by an exact reduction to
[-1/4, 1/4] turn and a degree-23 Taylor polynomial (truncation < 1e-20), and the harmonics are
summed as a running sum in order of increasing wavenumber.  The scalar call and
:meth:`RandomIrregularity.values` run the same operations and agree bit for bit.  A
user-supplied spectrum keeps this property if its ``density`` uses only such operations.

Evaluation, measured on one core (AMD EPYC, numpy 2.4) with the default 220 harmonics:
* :class:`RandomIrregularity` sums directly: exact at any x, no range to fix in advance;
  ~22 us per scalar call, ~12 ns per harmonic and position in ``values``.  A co-simulation
  step of the direct backend costs ~130 us and calls z about 3 times (coupling iterations),
  so direct summation would add ~50 %.
* :class:`GriddedIrregularity` (``RandomIrregularity.on_grid(x_start, x_end)``) tabulates z
  and its exact slope z' every lambda_min/16 and interpolates with cubic Hermite polynomials
  (C1, error <= sum_j a_j (Omega_j h)^4 / 384, reported as ``error_bound``): ~1 us per scalar
  call after ~5 us per grid point of set-up (0.8 s for 10 km at lambda_min = 1 m), and the same
  bit-for-bit guarantee.  Outside [x_start, x_end] it falls back to the direct sum.
"""
from __future__ import annotations

import array
import math
import operator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .params import check_positive
from .spectra import ProfileSpectrum, get_spectrum

#: Default bins per octave.  32 gives relative line spacings dOmega/Omega of 1.6-3.1 %, much
#: finer than the third-octave bands (23 %) in which track spectra are quoted and analysed, and
#: ~30 lines in the lowest octave, which holds about half the variance of the FRA/ORE spectra,
#: so z is close to Gaussian there too (excess kurtosis ~ -3/(2n) ~ -0.05 for n lines of equal
#: size).  With the default 1-120 m band that is 220 harmonics.
DEFAULT_PER_OCTAVE = 32
_MAX_PER_OCTAVE = 4096  # guards memory: values() holds chunk x harmonics arrays

#: Minimum number of time steps per shortest wavelength accepted by :func:`check_resolution`.
#: A fixed-step co-simulation sees z at the communication points and interpolates linearly in
#: between; a cosine sampled n times per wavelength is then wrong by up to 1 - cos(pi/n), 4.9 %
#: at n = 10 (20 % at n = 5), and a second difference of the samples (the wheel's acceleration)
#: is wrong by about (pi/n)^2/3, 3.3 % at n = 10.  The shortest waves are also the weakest of the
#: band, so 10 keeps the band's contact-force content within a few per cent.
MIN_STEPS_PER_WAVELENGTH = 10.0

_CHUNK = 256  # positions per block in values(): 256 x 220 doubles (450 kB) stay in cache
_TURN = 2.0 * math.pi


def _minus_sin_coefficients(n_terms: int) -> tuple[float, ...]:
    """c_k with -sin(2 pi b) = b * sum_k c_k (b^2)^k (Taylor), from exact-order basic operations."""
    coeffs, c = [], -_TURN
    for k in range(n_terms):
        coeffs.append(c)
        c = -c * _TURN * _TURN / ((2 * k + 2) * (2 * k + 3))
    return tuple(coeffs)


#: 12 terms (degree 23): the first omitted one is (pi/2)^25/25! < 1e-20 for |2 pi b| <= pi/2.
_COEFFS = _minus_sin_coefficients(12)


def _cos_turns(t: np.ndarray) -> np.ndarray:
    """cos(2 pi t) for t in turns, with correctly rounded elementwise operations only.

    With a = |t - rint(t)| in [0, 1/2] (exact) and b = a - 1/4 in [-1/4, 1/4]:
    cos(2 pi a) = -sin(2 pi b), an odd Taylor polynomial; abs. error < 4e-16.
    """
    r = np.rint(t)
    np.subtract(t, r, out=r)
    np.abs(r, out=r)
    r -= 0.25
    w = r * r
    c = np.full_like(w, _COEFFS[-1])
    for ck in _COEFFS[-2::-1]:
        c *= w
        c += ck
    c *= r
    return c


def _ordered_sum(terms: np.ndarray) -> np.ndarray:
    """Sum over the last axis as the running sum ((t0 + t1) + t2) + ... (np.add.accumulate is
    defined by that order, so the result does not depend on NumPy's reduction strategy)."""
    return np.add.accumulate(terms, axis=-1)[..., -1]


def _uniform_doubles(seed: int, n: int) -> np.ndarray:
    """n doubles in [0, 1) from PCG64(SeedSequence(seed)): top 53 bits of each raw output."""
    raw = np.random.PCG64(np.random.SeedSequence(seed)).random_raw(n)
    return (raw >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def _octave_edges(f_lo: float, f_hi: float, per_octave: int) -> np.ndarray:
    """Bin edges [cycles/m]: per_octave equal bins per octave from f_lo, cut at f_hi."""
    edges, base = [], f_lo
    while base < f_hi:
        edges.extend(base + i * (base / per_octave) for i in range(per_octave))
        base = base * 2.0
    edges = [e for e in edges if e < f_hi]
    # a last bin narrower than half its neighbour is merged into it
    if len(edges) > 1 and (f_hi - edges[-1]) < 0.5 * (edges[-1] - edges[-2]):
        edges.pop()
    edges.append(f_hi)
    return np.array(edges, dtype=float)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class RandomIrregularity:
    """A random-phase realisation z(x) [m] of ``spectrum`` over [lambda_min, lambda_max].

    spectrum    a :class:`~track_model.spectra.ProfileSpectrum` or a registered name
                ("fra-1".."fra-6", "ore-low", "ore-high")
    seed        integer >= 0; the same seed gives the same profile bit for bit
    lambda_min  shortest wavelength [m] (> 0), default 1 m
    lambda_max  longest wavelength [m] (> lambda_min), default 120 m
    per_octave  wavenumber bins (one harmonic each) per octave, integer 1..4096

    Call it as z(x) [m] at rail position x [m], or :meth:`values` for an array of positions.
    """

    spectrum: ProfileSpectrum | str
    seed: int
    lambda_min: float = 1.0
    lambda_max: float = 120.0
    per_octave: int = DEFAULT_PER_OCTAVE
    _freq: np.ndarray = field(init=False, repr=False, compare=False)  # f_j = Omega_j/2pi [1/m]
    _amp: np.ndarray = field(init=False, repr=False, compare=False)  # a_j [m]
    _turns: np.ndarray = field(init=False, repr=False, compare=False)  # phi_j / 2pi
    _edges: np.ndarray = field(init=False, repr=False, compare=False)  # bin edges [1/m]

    def __post_init__(self) -> None:
        spec = get_spectrum(self.spectrum) if isinstance(self.spectrum, str) else self.spectrum
        if not (callable(getattr(spec, "density", None)) and callable(getattr(spec, "variance", None))):
            raise ValueError(f"`spectrum` must be a profile spectrum or a spectrum name, got {self.spectrum!r}")
        object.__setattr__(self, "spectrum", spec)
        object.__setattr__(self, "seed", _check_int("seed", self.seed, 0, None))
        lmin = check_positive("lambda_min", self.lambda_min, "m")
        lmax = check_positive("lambda_max", self.lambda_max, "m")
        if not lmax > lmin:
            raise ValueError(f"`lambda_max` must be > lambda_min = {lmin} m, got {self.lambda_max!r}")
        object.__setattr__(self, "lambda_min", lmin)
        object.__setattr__(self, "lambda_max", lmax)
        n_oct = _check_int("per_octave", self.per_octave, 1, _MAX_PER_OCTAVE)
        object.__setattr__(self, "per_octave", n_oct)

        edges = _octave_edges(1.0 / lmax, 1.0 / lmin, n_oct)
        n = edges.size - 1
        u = _uniform_doubles(self.seed, 2 * n)  # first n: position in the bin, next n: phase
        df = edges[1:] - edges[:-1]
        freq = edges[:-1] + u[:n] * df
        freq = np.minimum(freq, edges[1:])  # guards the last ulp
        s = np.asarray(spec.density(_TURN * freq), dtype=float)
        amp = np.sqrt(2.0 * s * (_TURN * df))
        for name, value in (("_freq", freq), ("_amp", amp), ("_turns", u[n:].copy()), ("_edges", edges)):
            object.__setattr__(self, name, _readonly(value))

    # --- evaluation -------------------------------------------------------------------------
    def __call__(self, x: float) -> float:
        """z(x) [m] at rail position x [m]."""
        xf = float(x)
        if not math.isfinite(xf):
            raise ValueError(f"`x` must be a finite position in m, got {x!r}")
        t = self._freq * xf
        t += self._turns
        terms = _cos_turns(t)
        terms *= self._amp
        return float(_ordered_sum(terms))

    def values(self, x: ArrayLike) -> np.ndarray:
        """z at each position of ``x`` [m] (any shape); same bits as calling z element by element."""
        xs = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(xs)):
            raise ValueError("`x` must hold finite positions in m")
        flat = xs.ravel()
        out = np.empty(flat.size)
        for i in range(0, flat.size, _CHUNK):
            t = self._freq * flat[i : i + _CHUNK, None]
            t += self._turns
            terms = _cos_turns(t)
            terms *= self._amp
            out[i : i + _CHUNK] = _ordered_sum(terms)
        return out.reshape(xs.shape)

    def slopes(self, x: ArrayLike) -> np.ndarray:
        """dz/dx at each position of ``x`` [m/m]: -sum_j a_j Omega_j sin(Omega_j x + phi_j)."""
        xs = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(xs)):
            raise ValueError("`x` must hold finite positions in m")
        flat = xs.ravel()
        out = np.empty(flat.size)
        coef = self._amp * (_TURN * self._freq)
        for i in range(0, flat.size, _CHUNK):
            t = self._freq * flat[i : i + _CHUNK, None]
            t += self._turns
            t -= 0.25  # -sin(2 pi t) = -cos(2 pi (t - 1/4))
            terms = _cos_turns(t)
            terms *= coef
            out[i : i + _CHUNK] = -_ordered_sum(terms)
        return out.reshape(xs.shape)

    def on_grid(self, x_start: float, x_end: float, step: float | None = None) -> GriddedIrregularity:
        """This profile tabulated on [x_start, x_end] [m] for fast calls (:class:`GriddedIrregularity`)."""
        return GriddedIrregularity(self, x_start, x_end, step)

    # --- the construction, for checks ----------------------------------------------------------
    @property
    def wavenumbers(self) -> np.ndarray:
        """Omega_j [rad/m], increasing, one per bin."""
        return _readonly(_TURN * self._freq)

    @property
    def amplitudes(self) -> np.ndarray:
        """a_j = sqrt(2 S(Omega_j) dOmega_j) [m]."""
        return self._amp

    @property
    def phases(self) -> np.ndarray:
        """phi_j [rad] in [0, 2 pi)."""
        return _readonly(_TURN * self._turns)

    @property
    def bin_edges(self) -> np.ndarray:
        """Edges of the wavenumber bins [rad/m], from 2 pi/lambda_max to 2 pi/lambda_min."""
        return _readonly(_TURN * self._edges)

    @property
    def variance(self) -> float:
        """sum_j a_j^2 / 2 [m^2]: the mean square of this realisation over an infinite length."""
        return float(0.5 * np.sum(self._amp * self._amp))


#: Default grid spacing of GriddedIrregularity, as a fraction of lambda_min: the cubic Hermite
#: error (Omega h)^4/384 is 6e-5 of the shortest harmonic's amplitude at h = lambda_min/16.
GRID_POINTS_PER_WAVELENGTH = 16
_MAX_GRID_POINTS = 5_000_000  # 80 MB of table


@dataclass(frozen=True)
class GriddedIrregularity:
    """A :class:`RandomIrregularity` tabulated for fast evaluation (cubic Hermite, exact slopes).

    source          the profile
    x_start, x_end  tabulated range [m], x_start < x_end; outside it z is the direct sum
    step            grid spacing h [m] in (0, lambda_min/4]; default lambda_min/16
    """

    source: RandomIrregularity
    x_start: float
    x_end: float
    step: float | None = None
    _z: array.array = field(init=False, repr=False, compare=False)
    _dz: array.array = field(init=False, repr=False, compare=False)  # h z'(x_k) [m]

    def __post_init__(self) -> None:
        if not isinstance(self.source, RandomIrregularity):
            raise ValueError(f"`source` must be a RandomIrregularity, got {type(self.source).__name__}")
        a, b = (float(getattr(self, n)) for n in ("x_start", "x_end"))
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ValueError(f"`x_start`, `x_end` must be finite positions in m, got {a!r}, {b!r}")
        if not b > a:
            raise ValueError(f"`x_end` must be > x_start = {a} m, got {b!r}")
        hmax = self.source.lambda_min / 4.0
        h = self.source.lambda_min / GRID_POINTS_PER_WAVELENGTH if self.step is None else self.step
        h = check_positive("step", h, "m")
        if h > hmax:
            raise ValueError(f"`step` must be in (0, lambda_min/4 = {hmax:g}] m, got {self.step!r}")
        n = math.ceil((b - a) / h) + 1
        if n > _MAX_GRID_POINTS:
            raise ValueError(
                f"`step` = {h:g} m over [{a:g}, {b:g}] m needs {n} grid points, more than {_MAX_GRID_POINTS}"
            )
        xk = a + np.arange(n) * h
        for name, value in (("x_start", a), ("x_end", b), ("step", h)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_z", array.array("d", self.source.values(xk).tolist()))
        object.__setattr__(self, "_dz", array.array("d", (h * self.source.slopes(xk)).tolist()))

    @property
    def lambda_min(self) -> float:
        """Shortest wavelength of the source profile [m] (for :func:`check_resolution`)."""
        return self.source.lambda_min

    @property
    def error_bound(self) -> float:
        """Bound on |z_interpolated - z| [m] inside the range: sum_j a_j (Omega_j h)^4 / 384."""
        wh = self.source.wavenumbers * self.step
        return float(np.sum(self.source.amplitudes * (wh * wh) * (wh * wh)) / 384.0)

    def __call__(self, x: float) -> float:
        """z(x) [m]."""
        xf = float(x)
        a, h, n = self.x_start, self.step, len(self._z)
        if not (a <= xf <= self.x_end):
            return self.source(xf)  # also raises for non-finite x
        k = min(int((xf - a) / h), n - 2)
        s = (xf - (a + k * h)) / h
        z, dz = self._z, self._dz
        s1 = 1.0 - s
        return (s1 * s1 * ((1.0 + 2.0 * s) * z[k] + s * dz[k])
                + s * s * ((3.0 - 2.0 * s) * z[k + 1] - s1 * dz[k + 1]))

    def values(self, x: ArrayLike) -> np.ndarray:
        """z at each position of ``x`` [m]; same bits as calling z element by element."""
        xs = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(xs)):
            raise ValueError("`x` must hold finite positions in m")
        a, h, n = self.x_start, self.step, len(self._z)
        inside = (xs >= a) & (xs <= self.x_end)
        out = np.empty(xs.shape)
        out[~inside] = self.source.values(xs[~inside])
        xi = xs[inside]
        k = np.minimum(((xi - a) / h).astype(np.int64), n - 2)
        s = (xi - (a + k * h)) / h
        z, dz = np.frombuffer(self._z), np.frombuffer(self._dz)
        s1 = 1.0 - s
        out[inside] = (s1 * s1 * ((1.0 + 2.0 * s) * z[k] + s * dz[k])
                       + s * s * ((3.0 - 2.0 * s) * z[k + 1] - s1 * dz[k + 1]))
        return out


def _check_int(name: str, value: object, lo: int, hi: int | None) -> int:
    rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
    if isinstance(value, bool):
        raise ValueError(f"`{name}` must be an integer {rng}, got {value!r}")
    try:
        i = operator.index(value)  # rejects floats such as 1.5 and 2.0
    except TypeError:
        raise ValueError(f"`{name}` must be an integer {rng}, got {value!r}") from None
    if i < lo or (hi is not None and i > hi):
        raise ValueError(f"`{name}` must be an integer {rng}, got {value!r}")
    return int(i)


def check_resolution(
    irregularity: RandomIrregularity | GriddedIrregularity,
    v: float,
    step: float,
    min_steps: float = MIN_STEPS_PER_WAVELENGTH,
) -> float:
    """Raise ValueError unless the time step resolves the shortest wavelength at speed v.

    v [m/s] (>= 0), step [s] (> 0).  Requires lambda_min / (v step) >= min_steps (default
    :data:`MIN_STEPS_PER_WAVELENGTH`); returns that number of steps per shortest wavelength
    (inf at v = 0).
    """
    vv = check_positive("v", v, "m/s", allow_zero=True)
    h = check_positive("step", step, "s")
    n_min = check_positive("min_steps", min_steps, "steps per wavelength")
    lmin = irregularity.lambda_min
    travel = vv * h
    if travel == 0.0:
        return math.inf
    n = lmin / travel
    if n < n_min:
        raise ValueError(
            f"`step` = {h:g} s at `v` = {vv:g} m/s moves {travel:g} m per step: "
            f"`lambda_min` = {lmin:g} m gets {n:.3g} steps per wavelength, fewer than {n_min:g}; "
            f"use step <= {lmin / (n_min * vv):.3g} s or a longer lambda_min"
        )
    return n
