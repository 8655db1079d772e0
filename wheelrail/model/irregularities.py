"""The scenario's random irregularity and wheel flats: validation at the boundary and the
physics objects (track_model.random_irregularity, track_model.wheel_flat).

* ``psd`` names a spectrum of :mod:`track_model.spectra`; the realisation of ``seed`` over
  [lambda_min, lambda_max] is tabulated on a fixed grid [:data:`GRID_START`, :data:`GRID_END`]
  (cubic Hermite with exact slopes, lambda_min/32 apart, :data:`GRID_PER_WAVELENGTH`: error
  bound 2e-9 m for fra-5, 2e-5 of the static Hertz compression; outside it the exact sum),
  the same whatever the vehicle, so every backend and every FMU (which does not know the
  vehicle) evaluates the same profile to the last bit.
* A step too coarse for the shortest wavelength or for a flat is refused (aliasing the
  excitation would be silent otherwise): at least
  :data:`~track_model.random_irregularity.MIN_STEPS_PER_WAVELENGTH` steps per lambda_min and
  per flat length.
"""
from __future__ import annotations

import functools
import math

from track_model.random_irregularity import MIN_STEPS_PER_WAVELENGTH, GriddedIrregularity, RandomIrregularity
from track_model.spectra import SPECTRA, get_spectrum
from track_model.wheel_flat import WheelFlat

from ..errors import ScenarioError
from .choices import IrregularityKind

#: The tabulated stretch of a random profile [m]: from 50 m behind x = 0 (where the leading
#: wheel starts; a car's last wheelset starts 20.5 m behind) to 2 km (20 s at 100 m/s):
#: ~66 000 points, 1 MB, ~0.3 s to build at lambda_min = 1 m.
GRID_START, GRID_END = -50.0, 2000.0
#: Grid points per shortest wavelength (the interpolation error falls like its 4th power).
GRID_PER_WAVELENGTH = 32


def check_random(psd: str, irregularity: IrregularityKind, seed: int, lambda_min: float, lambda_max: float,
                 v: float, step: float, psd_ramp: float = 0.0) -> None:
    """ScenarioError naming the key unless the random-irregularity keys make a realisation the
    step resolves."""
    if irregularity == IrregularityKind.PSD and not psd:
        raise ScenarioError('scenario key `psd` must name a spectrum when irregularity = "psd" '
                            f"({', '.join(SPECTRA)})", key="psd")
    if not psd:
        return
    if irregularity == IrregularityKind.NONE:
        raise ScenarioError(f'scenario key `irregularity` = "none" with `psd` = {psd!r}: use irregularity = "psd" '
                            '(or "corrugation" / "profile" to add the random profile to those)', key="irregularity")
    try:
        get_spectrum(psd)
    except ValueError:
        raise ScenarioError(f"scenario key `psd` must be one of {', '.join(SPECTRA)}, got {psd!r}",
                            key="psd") from None
    if seed < 0:
        raise ScenarioError(f"scenario key `seed` must be an integer >= 0, got {seed!r}", key="seed")
    for key, value in (("lambda_min", lambda_min), ("lambda_max", lambda_max)):
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"scenario key `{key}` must be > 0 m, got {value!r}", key=key)
    if not (math.isfinite(psd_ramp) and psd_ramp >= 0):
        raise ScenarioError(f"scenario key `psd_ramp` must be >= 0 m, got {psd_ramp!r}", key="psd_ramp")
    if not lambda_max > lambda_min:
        raise ScenarioError(f"scenario key `lambda_max` must be > lambda_min = {lambda_min:g} m, got {lambda_max!r}",
                            key="lambda_max")
    travel = v * step
    if travel > 0 and lambda_min / travel < MIN_STEPS_PER_WAVELENGTH:
        raise ScenarioError(
            f"scenario key `lambda_min` = {lambda_min:g} m gets {lambda_min / travel:.3g} steps per wavelength at "
            f"v = {v:g} m/s and step = {step:g} s, fewer than {MIN_STEPS_PER_WAVELENGTH:g}: use step <= "
            f"{lambda_min / (MIN_STEPS_PER_WAVELENGTH * v):.3g} s or lambda_min >= "
            f"{MIN_STEPS_PER_WAVELENGTH * travel:.3g} m", key="lambda_min")


@functools.lru_cache(maxsize=64)
def random_profile(psd: str, seed: int, lambda_min: float, lambda_max: float) -> GriddedIrregularity:
    """The realisation, tabulated on [GRID_START, GRID_END] (cached: sweeps over other keys share it)."""
    source = RandomIrregularity(psd, seed, lambda_min, lambda_max)
    return source.on_grid(GRID_START, GRID_END, lambda_min / GRID_PER_WAVELENGTH)


def check_flats(flat_length: tuple[float, ...], flat_depth: tuple[float, ...], flat_x0: tuple[float, ...],
                wheel_radius: float, n_contacts: int, v: float, step: float) -> None:
    """ScenarioError naming the key unless the flat keys describe flats the step resolves."""
    if not flat_length:
        if flat_depth or flat_x0:
            key = "flat_depth" if flat_depth else "flat_x0"
            raise ScenarioError(f"scenario key `{key}` needs `flat_length` (one entry per wheel)", key=key)
        return
    if len(flat_length) > n_contacts:
        raise ScenarioError(f"scenario key `flat_length` must hold at most one length per wheel ({n_contacts}), "
                            f"got {len(flat_length)}", key="flat_length")
    for key, values in (("flat_depth", flat_depth), ("flat_x0", flat_x0)):
        if values and len(values) != len(flat_length):
            raise ScenarioError(f"scenario key `{key}` must hold one entry per `flat_length` entry "
                                f"({len(flat_length)}), got {len(values)}", key=key)
    if not (math.isfinite(wheel_radius) and wheel_radius > 0):
        raise ScenarioError(f"scenario key `wheel_radius` must be > 0 m, got {wheel_radius!r}", key="wheel_radius")
    for i, length in enumerate(flat_length):
        if length == 0.0:
            continue
        try:
            flat = _flat(i, flat_length, flat_depth, flat_x0, wheel_radius)
        except ValueError as exc:
            key = {"length": "flat_length", "depth": "flat_depth", "radius": "wheel_radius", "x0": "flat_x0"}.get(
                str(exc).split("`")[1] if "`" in str(exc) else "", "flat_length")
            raise ScenarioError(f"scenario key `{key}` (wheel {i + 1}): {exc}", key=key) from None
        travel = v * step
        if travel > 0 and flat.length / travel < MIN_STEPS_PER_WAVELENGTH:
            raise ScenarioError(
                f"scenario key `flat_length` = {flat.length:g} m (wheel {i + 1}) gets {flat.length / travel:.3g} steps "
                f"at v = {v:g} m/s and step = {step:g} s, fewer than {MIN_STEPS_PER_WAVELENGTH:g}: use step <= "
                f"{flat.length / (MIN_STEPS_PER_WAVELENGTH * v):.3g} s", key="flat_length")


def normalise_flats(flat_length, flat_depth, flat_x0) -> tuple[tuple[float, ...], ...]:  # noqa: ANN001
    """One spelling per set of flats: no wheels without a flat at the end, and depths or
    positions that are all 0 (the defaults) left out."""
    last = max((i + 1 for i, length in enumerate(flat_length) if length != 0.0), default=0)
    lengths, depths, x0s = (tuple(float(x) for x in values[:last]) for values in (flat_length, flat_depth, flat_x0))
    return lengths, depths if any(depths) else (), x0s if any(x0s) else ()


def _flat(i: int, flat_length, flat_depth, flat_x0, wheel_radius: float) -> WheelFlat:  # noqa: ANN001
    depth = flat_depth[i] if flat_depth and flat_depth[i] != 0.0 else None
    x0 = flat_x0[i] if flat_x0 else 0.0
    return WheelFlat(flat_length[i], wheel_radius, depth, x0)


def wheel_flats(flat_length: tuple[float, ...], flat_depth: tuple[float, ...], flat_x0: tuple[float, ...],
                wheel_radius: float) -> tuple[WheelFlat | None, ...]:
    """The flat of each wheel listed (None for a length of 0); () without flats."""
    return tuple(None if length == 0.0 else _flat(i, flat_length, flat_depth, flat_x0, wheel_radius)
                 for i, length in enumerate(flat_length))
