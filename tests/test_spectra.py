"""Track-profile spectra: closed-form band variances, ordering, values, registry, validation."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from track_model.spectra import (
    FRA_AV_CM2,
    SPECTRA,
    FraSpectrum,
    OreSpectrum,
    fra_spectrum,
    get_spectrum,
    ore_spectrum,
)

NAMES = ["fra-1", "fra-2", "fra-3", "fra-4", "fra-5", "fra-6", "ore-low", "ore-high"]

#: Bands [rad/m]: the default 1-120 m band, single octaves at both ends, short waves
#: (0.1-1 m) where the closed form loses the most digits, and a narrow band.
BANDS = [
    (2 * math.pi / 120, 2 * math.pi),
    (2 * math.pi / 120, 4 * math.pi / 120),
    (math.pi, 2 * math.pi),
    (2 * math.pi, 20 * math.pi),
    (0.8, 0.81),
]


def _quad(f, lo: float, hi: float) -> float:
    """Adaptive Gauss-Kronrod, split into octaves so each piece is smooth and O(1) in shape."""
    if math.isinf(hi):
        return integrate.quad(f, lo, math.inf, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    edges = [lo]
    while edges[-1] * 2 < hi:
        edges.append(edges[-1] * 2)
    edges.append(hi)
    return math.fsum(
        integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-13, limit=200)[0] for a, b in zip(edges, edges[1:])
    )


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("band", BANDS)
def test_closed_form_variance_matches_quadrature(name, band):
    # Tolerance 1e-10 relative: quad on smooth rational octave pieces reaches ~1e-14, and the
    # closed form loses at most log10(Omega^2/Omega_c^2) ~ 3 digits at 63 rad/m (module
    # docstring), so 1e-10 is a few orders above both errors yet catches any wrong term.
    spec = get_spectrum(name)
    lo, hi = band
    exact = _quad(lambda w: float(spec.density(w)), lo, hi)
    assert spec.variance(lo, hi) == pytest.approx(exact, rel=1e-10, abs=0.0)


@pytest.mark.parametrize("name", NAMES)
def test_variance_of_the_tail_and_additivity(name):
    spec = get_spectrum(name)
    lo, mid = 2 * math.pi / 120, 1.0
    # the tail to infinity converges (S ~ Omega^-4); same 1e-10 reasoning as above
    tail = _quad(lambda w: float(spec.density(w)), mid, math.inf)
    assert spec.variance(mid, math.inf) == pytest.approx(tail, rel=1e-10)
    # additivity over adjacent bands, to rounding (1e-13: a few ulps of each term)
    assert spec.variance(lo, mid) + spec.variance(mid, math.inf) == pytest.approx(
        spec.variance(lo, math.inf), rel=1e-13
    )


def test_ore_is_integrable_from_zero():
    spec = get_spectrum("ore-low")
    exact = integrate.quad(lambda w: float(spec.density(w)), 0.0, 1.0, epsabs=0.0, epsrel=1e-13)[0]
    assert spec.variance(0.0, 1.0) == pytest.approx(exact, rel=1e-10)
    # whole spectrum in closed form: A_v Oc^2/(Oc^2 - Or^2) * (pi/2)(1/Or - 1/Oc)
    a, b, av = 0.0206, 0.8246, 4.032e-7
    assert spec.variance(0.0, math.inf) == pytest.approx(
        av * b * b / (b * b - a * a) * (math.pi / 2) * (1 / a - 1 / b), rel=1e-13
    )


def test_fra_classes_are_ordered_class_6_best():
    av = [get_spectrum(f"fra-{c}").A_v for c in range(1, 7)]
    assert all(x > y for x, y in zip(av, av[1:]))  # A_v strictly decreasing with the class
    omega = np.array([0.1, 1.0, 5.0])
    dens = np.array([get_spectrum(f"fra-{c}").density(omega) for c in range(1, 7)])
    assert np.all(np.diff(dens, axis=0) < 0)
    var = [get_spectrum(f"fra-{c}").variance(2 * math.pi / 120, 2 * math.pi) for c in range(1, 7)]
    assert all(x > y for x, y in zip(var, var[1:]))
    assert get_spectrum("ore-high").A_v > get_spectrum("ore-low").A_v


def test_density_values_against_the_formula_written_out():
    # Written out independently with the published constants; 1e-14 relative: the same
    # handful of roundings in a different order.
    for omega in (0.05, 0.8245, 1.0, 6.0):
        for c, av_cm2 in zip(range(1, 7), (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)):
            expected = 0.25 * av_cm2 * 1e-4 * 0.8245**2 / (omega**2 * (omega**2 + 0.8245**2))
            assert float(get_spectrum(f"fra-{c}").density(omega)) == pytest.approx(expected, rel=1e-14)
        for lvl, av in (("low", 4.032e-7), ("high", 1.080e-6)):
            expected = av * 0.8246**2 / ((omega**2 + 0.0206**2) * (omega**2 + 0.8246**2))
            assert float(get_spectrum(f"ore-{lvl}").density(omega)) == pytest.approx(expected, rel=1e-14)
    # a hand value: FRA class 6 at Omega = 1 rad/m, 0.25*0.0339e-4*0.67980/(1*1.67980) m^2/(rad/m)
    assert float(get_spectrum("fra-6").density(1.0)) == pytest.approx(3.4298e-7, rel=1e-4)


def test_density_is_vectorised():
    spec = get_spectrum("fra-4")
    w = np.linspace(0.1, 6.0, 12).reshape(3, 4)
    d = spec.density(w)
    assert d.shape == (3, 4)
    assert np.array_equal(d.ravel(), np.array([float(spec.density(x)) for x in w.ravel()]))


def test_registry_and_lookup():
    assert list(SPECTRA) == NAMES
    assert get_spectrum("fra-3") == fra_spectrum(3)
    assert get_spectrum("ore-high") == ore_spectrum("high")
    assert get_spectrum("fra-6").A_v == pytest.approx(FRA_AV_CM2[5] * 1e-4, rel=1e-15)
    with pytest.raises(ValueError) as err:
        get_spectrum("fra-7")
    msg = str(err.value)
    assert "\n" not in msg and "`spectrum`" in msg and all(n in msg for n in NAMES)
    with pytest.raises(ValueError, match="`track_class`"):
        fra_spectrum(0)
    with pytest.raises(ValueError, match="`level`"):
        ore_spectrum("medium")


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: FraSpectrum(A_v=-1.0), "`A_v`"),
        (lambda: FraSpectrum(A_v=1e-5, Omega_c=0.0), "`Omega_c`"),
        (lambda: FraSpectrum(A_v=1e-5, k=math.nan), "`k`"),
        (lambda: OreSpectrum(A_v=0.0), "`A_v`"),
        (lambda: OreSpectrum(A_v=1e-6, Omega_r=-0.1), "`Omega_r`"),
        (lambda: OreSpectrum(A_v=1e-6, Omega_c=0.01), "`Omega_c`"),
        (lambda: get_spectrum("fra-1").density([1.0, 0.0]), "`Omega`"),
        (lambda: get_spectrum("ore-low").density(-1.0), "`Omega`"),
        (lambda: get_spectrum("fra-1").variance(0.0, 1.0), "`Omega_lo`"),
        (lambda: get_spectrum("fra-1").variance(1.0, 0.5), "`Omega_hi`"),
        (lambda: get_spectrum("ore-low").variance(0.1, math.nan), "`Omega_hi`"),
    ],
)
def test_bad_inputs_give_one_line_errors_naming_the_field(make, field):
    with pytest.raises(ValueError) as err:
        make()
    msg = str(err.value)
    assert field in msg and "\n" not in msg
