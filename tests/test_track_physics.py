"""Physics of track_model against independent references (issue 2, points 5 and 6).

* the static Winkler beam (Hetényi): w = P beta / (2 K0), beta = (K0 / (4 EI))^(1/4);
* the undamped moving-load closed form, from the standard integral
  int_R dx / (x^4 + p x^2 + q) = pi / (sqrt(q) sqrt(p + 2 sqrt(q)))   (p > -2 sqrt(q)):
      alpha(0; v) = 1 / (2 sqrt(K0) sqrt(K1 - rho v^2 + 2 sqrt(EI K0)))   (c = 0),
  which also gives v_cr and the 1/sqrt(v_cr^2 - v^2) blow-up;
* the residue sum and the windowed quadrature of track_model.receptance against each other
  (they share no code), and the windowed quadrature against Cauchy's theorem;
* Eq. 18 as printed, and hand-made CSV profiles.
"""
from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

from track_model.irregularity import Corrugation, NoIrregularity
from track_model.params import TrackParams, check_speed
from track_model.receptance import alpha0, alpha_quadrature, alpha_residues, receptance_integral

TABLE1 = TrackParams()

#: Parameter variants: Table 1, without the Pasternak layer, undamped, both, heavy damping.
VARIANTS = {
    "table1": {},
    "no_pasternak": {"G_P": 0.0},
    "undamped": {"c": 0.0},
    "winkler_undamped": {"G_P": 0.0, "c": 0.0},
    "damping_x10": {"c": 15.6e3},
}
SPEED_FRACTIONS = (0.0, 0.05, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95)


def undamped_alpha0(p: TrackParams, v: float) -> float:
    """Closed form of alpha(0; v) [m/N] for c = 0 (module docstring)."""
    return 1.0 / (2.0 * math.sqrt(p.K0) * math.sqrt(p.K1 - p.rho * v * v + 2.0 * math.sqrt(p.EI * p.K0)))


def quartic_roots(p: TrackParams, v: float) -> np.ndarray:
    """Roots of EI k^4 + (K1 - rho v^2) k^2 - i c v k + K0 (Omega = 0), written out here."""
    return np.roots([p.EI, 0.0, p.K1 - p.rho * v * v, -1j * p.c * v, p.K0])


# ------------------------------------------------------------------ static limit
@pytest.mark.parametrize("c", [0.0, 1.56e3])
@pytest.mark.parametrize("v", [0.0, 1e-3, 1e-2])
def test_alpha0_static_limit_matches_winkler_beam(v: float, c: float) -> None:
    """K1 = 0, v -> 0: alpha(0) -> beta/(2 K0).  The speed correction is relative
    O((v/v_cr)^2) <= 6e-10 at v = 1e-2 m/s and the damping term c v k is O((c v)^2) even
    smaller, so 1e-9 (and 1e-13 at v = 0, pure rounding) is a fair tolerance.  abs=0: pytest's
    default abs, 1e-12, would be the whole tolerance for these ~1e-8 m/N.  Measured: at most 0.29
    of it (the speed correction), the same on the Haswell, Sandybridge and Nehalem BLAS kernels."""
    p = TrackParams(G_P=0.0, c=c)
    beta = (p.K0 / (4.0 * p.E * p.I)) ** 0.25
    static = beta / (2.0 * p.K0)
    rel = 1e-13 if v == 0.0 else 1e-9
    assert alpha0(p, v) == pytest.approx(static, rel=rel, abs=0)
    assert alpha_quadrature(p, v).real == pytest.approx(static, rel=rel, abs=0)
    assert receptance_integral(p, v) == pytest.approx(2.0 * math.pi * static, rel=rel, abs=0)


def test_alpha0_table1_value() -> None:
    """Table 1 at 100 m/s: the quasi-static track spring 1/alpha(0) ~ 1.92e7 N/m, so the static
    rail deflection under P0 = 98.1 kN is ~5.1 mm (a sanity check on units, 1e-6)."""
    a = alpha0(TABLE1, 100.0)
    assert 1.0 / a == pytest.approx(1.9215556e7, rel=1e-6)
    assert 98.1e3 * a == pytest.approx(5.105e-3, rel=1e-3)


# ------------------------------------------------------------------ residues vs quadrature
@pytest.mark.parametrize("frac", SPEED_FRACTIONS)
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_residues_agree_with_windowed_quadrature(variant: str, frac: float) -> None:
    """The two evaluations of I(v)/2pi agree to 1e-8 (the issue's requirement) up to
    0.95 v_cr; the imaginary part of the quadrature (odd integrand) vanishes to the same
    tolerance, and the residue sum is real."""
    p = TrackParams(**VARIANTS[variant])
    v = frac * p.v_cr
    a_res = alpha_residues(p, v)
    a_quad = alpha_quadrature(p, v)
    assert abs(a_res.imag) <= 1e-12 * abs(a_res.real)
    assert a_quad.real == pytest.approx(a_res.real, rel=1e-8)
    assert abs(a_quad.imag) <= 1e-8 * abs(a_res.real)
    assert alpha0(p, v) == a_res.real
    assert a_res.real > 0.0


@pytest.mark.parametrize("frac", SPEED_FRACTIONS)
@pytest.mark.parametrize("variant", ["undamped", "winkler_undamped"])
def test_undamped_alpha0_matches_closed_form(variant: str, frac: float) -> None:
    """c = 0: both evaluations against the closed form of the module docstring, 1e-10
    (conditioning of the residue sum is benign below 0.95 v_cr; measured at most 1.2e-14 on the
    Haswell, Sandybridge and Nehalem BLAS kernels).  abs=0: pytest's default abs, 1e-12, is
    larger than 1e-10 alpha for alpha ~ 5e-8 m/N."""
    p = TrackParams(**VARIANTS[variant])
    v = frac * p.v_cr
    exact = undamped_alpha0(p, v)
    assert alpha0(p, v) == pytest.approx(exact, rel=1e-10, abs=0)
    assert alpha_quadrature(p, v).real == pytest.approx(exact, rel=1e-10, abs=0)


@pytest.mark.parametrize("strip_fraction", [-0.8, -0.3, 0.0, 0.3, 0.6, 0.9])
@pytest.mark.parametrize("frac", [0.05, 0.5, 0.95])
@pytest.mark.parametrize("variant", ["table1", "no_pasternak", "damping_x10"])
def test_quadrature_independent_of_window_shift(variant: str, frac: float, strip_fraction: float) -> None:
    """The exponential window moves the line to Im k = -eta/v.  Anywhere in the pole-free
    strip -min Im(upper roots) < -eta/v < min |Im(lower roots)| the result is the same
    (Cauchy), to the 1e-8 of the method comparison."""
    p = TrackParams(**VARIANTS[variant])
    v = frac * p.v_cr
    roots = quartic_roots(p, v)
    below = np.min(-roots.imag[roots.imag < 0])
    above = np.min(roots.imag[roots.imag > 0])
    eta = strip_fraction * v * (below if strip_fraction >= 0 else above)
    assert alpha_quadrature(p, v, eta=eta).real == pytest.approx(alpha0(p, v), rel=1e-8)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # epsrel unattainable at 0
@pytest.mark.parametrize("frac", [0.3, 0.95])
def test_window_shift_past_all_poles_gives_zero(frac: float) -> None:
    """Discriminating check of the window test: a line below all four roots (or above)
    encloses no pole together with the arc at infinity, so the integral vanishes.  Shows
    that the quadrature really integrates on the shifted line."""
    p = TABLE1
    v = frac * p.v_cr
    roots = quartic_roots(p, v)
    a = alpha0(p, v)
    eta_below = 2.0 * v * np.max(-roots.imag)
    eta_above = -2.0 * v * np.max(roots.imag)
    assert abs(alpha_quadrature(p, v, eta=eta_below)) <= 1e-8 * a
    assert abs(alpha_quadrature(p, v, eta=eta_above)) <= 1e-8 * a


@pytest.mark.parametrize(
    "Omega_over_cutoff, frac", [(0.25, 0.6), (0.9, 0.6), (1.5, 0.3), (3.0, 0.9)]
)
def test_harmonic_receptance_default_quadrature_matches_residues(Omega_over_cutoff: float, frac: float) -> None:
    """alpha(Omega; v) for a harmonic moving load (damped, so no root on the real axis):
    the quadrature with its default window agrees with the residues to 1e-8.  At Omega != 0
    a root lies as close as ~0.02 beta to the real axis (Table 1), so a fixed window of
    0.1 beta v would cross it (regression test)."""
    p = TABLE1
    v = frac * p.v_cr
    Omega = Omega_over_cutoff * p.cutoff_frequency
    a_res = alpha_residues(p, v, Omega)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # quad may report round-off near the sharp peak
        a_quad = alpha_quadrature(p, v, Omega)
    assert abs(a_quad - a_res) <= 1e-8 * abs(a_res)


# ------------------------------------------------------------------ critical velocity
def test_critical_velocity_table1() -> None:
    """v_cr = sqrt((K1 + 2 sqrt(EI K0))/rho): ~622 m/s with the shear layer, ~413 m/s without."""
    EI = 210e9 * 3055e-8
    K0, rho, K1 = 4.08e6, 60.0, 43.3e6 * 0.3
    # the same closed form, perhaps in another order: a few roundings, no BLAS (measured: exact)
    assert TABLE1.v_cr == pytest.approx(math.sqrt((K1 + 2.0 * math.sqrt(EI * K0)) / rho), rel=1e-14)
    assert TABLE1.v_cr == pytest.approx(622.1, abs=0.5)
    assert TrackParams(G_P=0.0).v_cr == pytest.approx(math.sqrt(2.0 * math.sqrt(EI * K0) / rho), rel=1e-14)
    assert TrackParams(G_P=0.0).v_cr == pytest.approx(413.0, abs=0.5)
    assert TrackParams(H_P=0.0).v_cr == TrackParams(G_P=0.0).v_cr


@pytest.mark.parametrize("variant", ["undamped", "winkler_undamped"])
def test_alpha0_grows_without_bound_at_critical_velocity(variant: str) -> None:
    """Undamped: alpha(0; v) sqrt(v_cr^2 - v^2) = 1/(2 sqrt(K0 rho)) as v -> v_cr, so alpha
    diverges like (v_cr - v)^(-1/2).  Down to 1e-6 below v_cr the residue sum keeps 1e-9
    (its roots approach a double root on the real axis, costing digits; measured at most 1.6e-10
    on the Haswell, Sandybridge and Nehalem BLAS kernels).  abs=0: alpha <= 4e-5 m/N, so 1e-9
    alpha is below pytest's default abs, 1e-12."""
    p = TrackParams(**VARIANTS[variant])
    limit = 1.0 / (2.0 * math.sqrt(p.K0 * p.rho))
    values = []
    for eps in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        v = p.v_cr * (1.0 - eps)
        a = alpha0(p, v)
        assert a == pytest.approx(undamped_alpha0(p, v), rel=1e-9, abs=0)
        assert a * math.sqrt(p.v_cr**2 - v * v) == pytest.approx(limit, rel=1e-9, abs=0)
        values.append(a)
    assert all(b > 3.0 * a for a, b in zip(values, values[1:]))  # ~ sqrt(10) per decade
    assert values[-1] > 500.0 * alpha0(p, 0.0)  # sqrt(v_cr / (2 eps v_cr)) ~ 700


def test_alpha0_increases_with_speed_table1() -> None:
    """With Table 1's light damping the steady deflection rises monotonically up to 0.95 v_cr."""
    a = [alpha0(TABLE1, f * TABLE1.v_cr) for f in np.linspace(0.0, 0.95, 39)]
    assert np.all(np.diff(a) > 0)


@pytest.mark.parametrize("variant", ["table1", "no_pasternak"])
@pytest.mark.parametrize("factor", [1.0, 1.0 + 1e-12, 1.5])
def test_speed_at_or_above_critical_is_refused(variant: str, factor: float) -> None:
    p = TrackParams(**VARIANTS[variant])
    v = p.v_cr * factor
    for fn in (alpha0, alpha_quadrature, receptance_integral, check_speed):
        with pytest.raises(ValueError, match=r"`v` must be >= 0 and < v_cr = [0-9.]+ m/s"):
            fn(p, v)


@pytest.mark.parametrize("v", [-1.0, float("nan"), float("inf"), "fast"])
def test_bad_speed_is_refused(v: object) -> None:
    with pytest.raises(ValueError, match=r"`v` must be"):
        check_speed(TABLE1, v)  # type: ignore[arg-type]


# ------------------------------------------------------------------ bad track parameters
@pytest.mark.parametrize("name, unit", [("E", "Pa"), ("I", "m^4"), ("rho", "kg/m"), ("K0", "N/m^2")])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_positive_track_parameters_refuse_bad_values(name: str, unit: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"`{name}` must be .*> 0 {re.escape(unit)}, got"):
        TrackParams(**{name: value})


@pytest.mark.parametrize("name, unit", [("c", "N.s/m^2"), ("G_P", "Pa"), ("H_P", "m")])
@pytest.mark.parametrize("value", [-1e-3, float("nan"), float("-inf")])
def test_nonnegative_track_parameters_refuse_bad_values(name: str, unit: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"`{name}` must be .*>= 0 {re.escape(unit)}, got"):
        TrackParams(**{name: value})


@pytest.mark.parametrize("name", ["c", "G_P", "H_P"])
def test_zero_damping_and_shear_layer_are_allowed(name: str) -> None:
    assert getattr(TrackParams(**{name: 0.0}), name) == 0.0


def test_non_numeric_track_parameter_is_refused() -> None:
    with pytest.raises(ValueError, match=r"`rho` must be a number"):
        TrackParams(rho="sixty")  # type: ignore[arg-type]


# ------------------------------------------------------------------ corrugation, Eq. 18
def eq18(t: float, v: float, e: float, x_z1: float, x_z2: float) -> float:
    """Eq. 18 exactly as printed: z = -(e/2)(1 - cos 2 pi v t) for x_z1/v <= t <= x_z2/v."""
    if x_z1 / v <= t <= x_z2 / v:
        return -(e / 2.0) * (1.0 - math.cos(2.0 * math.pi * v * t))
    return 0.0


@pytest.mark.parametrize("v", [50.0, 100.0, 137.0])
def test_corrugation_is_eq18_as_printed(v: float) -> None:
    """Sampled under the wheel at x = v t.  The two forms differ only in rounding of the
    cosine argument (2 pi (v t) vs (2 pi v) t, ~1e-14 rad at 2 pi 40), so abs 1e-12 e.
    Away from the end points the in/out decision is unambiguous."""
    e, x1, x2 = 0.35e-3, 20.0, 40.0
    corr = Corrugation(e=e, x_z1=x1, x_z2=x2)
    for t in np.linspace(0.0, 0.6, 6001):
        x = v * t
        if min(abs(x - x1), abs(x - x2)) < 1e-9:
            continue
        assert corr(x) == pytest.approx(eq18(t, v, e, x1, x2), abs=1e-12 * e)
    # the cosine's argument 2 pi x (~130 rad) rounds to ~3e-14 rad: second order at the crest, first
    # order at the quarter point (measured 1e-14 relative); abs=0, the values are ~1e-4 m
    assert corr(20.5) == pytest.approx(-e, rel=1e-12, abs=0)  # crest: the rail surface is raised by e
    assert corr(20.25) == pytest.approx(-e / 2.0, rel=1e-12, abs=0)
    assert Corrugation().e == e and (Corrugation().x_z1, Corrugation().x_z2) == (x1, x2)
    assert Corrugation().wavelength == 1.0


@pytest.mark.parametrize("wavelength", [0.5, 2.0, 3.7])
def test_corrugation_wavelength_parameter(wavelength: float) -> None:
    e = 1e-4
    corr = Corrugation(e=e, x_z1=0.0, x_z2=100.0, wavelength=wavelength)
    x = np.linspace(1.0, 90.0, 777)
    z = np.array([corr(xi) for xi in x])
    # two evaluations of the cosine's argument differ by ~eps 2 pi x / wavelength (< 1e-12 rad):
    # measured at most 1e-2 of these tolerances
    assert z == pytest.approx(-(e / 2.0) * (1.0 - np.cos(2.0 * np.pi * x / wavelength)), abs=1e-12 * e)
    zp = np.array([corr(xi + wavelength) for xi in x])
    assert zp == pytest.approx(z, abs=1e-11 * e)  # periodic with the given wavelength
    assert np.all(z <= 0.0) and z.min() == pytest.approx(-e, rel=1e-3)


@pytest.mark.parametrize("wavelength", [1.0, 0.5, 2.0, 4.0])
def test_corrugation_continuous_at_ends_for_integer_wavelengths(wavelength: float) -> None:
    """x_z1 = 20 m and x_z2 = 40 m are whole multiples of these wavelengths, so z is
    continuous there: |z(x_end +- d)| <= e (pi d / wavelength)^2 (Taylor of 1 - cos)."""
    e = 0.35e-3
    corr = Corrugation(e=e, x_z1=20.0, x_z2=40.0, wavelength=wavelength)
    for end in (20.0, 40.0):
        assert abs(corr(end)) <= 1e-12 * e
        for d in (1e-6, 1e-4, 1e-2):
            for x in (end - d, end + d):
                assert abs(corr(x)) <= e * (math.pi * d / wavelength) ** 2 * (1 + 1e-6) + 1e-15 * e
    assert corr(19.999) == 0.0 and corr(40.001) == 0.0


def test_corrugation_jumps_for_non_integer_end() -> None:
    """Contrast: with x_z1 = 20.25 m (a quarter wavelength) z jumps from 0 to -e/2."""
    corr = Corrugation(e=1e-4, x_z1=20.25, x_z2=40.0)
    assert corr(20.25 - 1e-9) == 0.0
    assert corr(20.25) == pytest.approx(-0.5e-4, rel=1e-9, abs=0)  # cos(2 pi 20.25) ~ 3e-14: rounding


def test_no_irregularity_and_zero_depth() -> None:
    assert NoIrregularity()(12.3) == 0.0
    assert Corrugation(e=0.0)(20.5) == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"e": -1e-4}, "e"),
        ({"e": float("nan")}, "e"),
        ({"wavelength": 0.0}, "wavelength"),
        ({"wavelength": -1.0}, "wavelength"),
        ({"x_z1": float("nan")}, "x_z1"),
        ({"x_z2": float("inf")}, "x_z2"),
        ({"x_z1": 40.0, "x_z2": 20.0}, "x_z2"),
    ],
)
def test_corrugation_refuses_bad_parameters(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=rf"`{name}` must be"):
        Corrugation(**kwargs)


def test_a_checked_speed_is_trusted_for_its_track_and_checked_again_for_another() -> None:
    """Validate once: check_speed returns the Speed it made as it is for any track with the same
    v_cr (so functions calling each other do not re-check), and checks it again for a track with
    another v_cr, where the same value can be out of range."""
    import pickle

    from track_model.params import Speed, check_speed

    p = TrackParams()
    v = check_speed(p, 30.0)
    assert isinstance(v, Speed) and v == 30.0 and check_speed(p, v) is v
    assert check_speed(TrackParams(), v) is v  # an equal track: the same v_cr
    assert type(v * 2.0) is float and repr(v) == "30.0"
    again = pickle.loads(pickle.dumps(v))
    assert isinstance(again, Speed) and again.v_cr == v.v_cr and check_speed(p, again) is again
    soft = TrackParams(K0=p.K0 / 1e6, G_P=0.0)  # v_cr far below 30 m/s
    assert soft.v_cr < 30.0
    with pytest.raises(ValueError, match=r"`v` must be >= 0 and < v_cr"):
        check_speed(soft, v)
