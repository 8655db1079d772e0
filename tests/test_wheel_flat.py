"""Wheel flats: geometry, periodicity, validation, and loss of contact of a wheel on a rigid rail.

The loss-of-contact tests simulate, here and independently of the package's vehicle code, a
single wheel mass m under its weight P0 = m g on a rigid rail with Hertz contact P = C_H xi^1.5
(xi = w - z, compression positive, Eq. 17 with w0 = 0), rolling at speed v over the flat.

What they show.  `impact_threshold_speed` is the rigid-constraint criterion: a wheel that
follows the dip exactly needs z'' = 2 pi^2 d v^2/L^2 at the flat's edges, and P = P0 - m z''
reaches zero at v_c.  A compliant contact does not follow exactly: z'' jumps from 0 to its
maximum A at the leading edge, and the contact spring overshoots that step.  For slow passage
(z'' nearly constant over a swing, r = Omega/omega << 1 with Omega = 2 pi v/L the flat's
wavenumber in time and omega the contact frequency) energy conservation in the frame of the
profile, m xi'' = m(g - A) - C_H xi^1.5 from rest at xi0 = (P0/C_H)^(2/3), brings xi to zero
when (2/5) C_H xi0^(5/2) <= m (g - A) xi0, i.e. A >= (3/5) g: the wheel lifts off at
v_H = sqrt(3/5) v_c = 0.775 v_c, whatever the stiffness (a linear spring: A >= g/2,
v_c/sqrt(2)).  At C_H = 98.92e9 N/m^1.5, r ~ 0.2 and the simulated v_H is 1.2 % above that.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from track_model.wheel_flat import MAX_DEPTH_RATIO, WheelFlat, impact_threshold_speed

M_WHEEL = 1125.0  # unsprung mass [kg] (paper, Table 1)
G = 9.81  # [m/s^2]
P0 = M_WHEEL * G  # static wheel load [N]: the wheel alone, no suspension
C_H = 98.92e9  # Hertz constant [N/m^1.5]
RADIUS = 0.46  # [m]
LENGTH = 0.06  # [m]
SQRT_3_5 = math.sqrt(3.0 / 5.0)  # slow-passage threshold ratio for the Hertz law (module doc)


@pytest.fixture(scope="module")
def flat() -> WheelFlat:
    return WheelFlat(length=LENGTH, radius=RADIUS)


# --- geometry -----------------------------------------------------------------------------------
def test_depth_formula_and_override():
    f = WheelFlat(length=LENGTH, radius=RADIUS)
    assert f.depth == pytest.approx(LENGTH**2 / (16 * RADIUS), rel=1e-15)  # 0.489 mm
    assert f.depth == pytest.approx(4.891e-4, rel=1e-3)
    assert WheelFlat(length=LENGTH, radius=RADIUS, depth=1e-3).depth == 1e-3


def test_shape_dip_max_at_mid_flat_zero_outside(flat):
    d, L = flat.depth, flat.length
    assert flat(-1.0) == 0.0 and flat(-1e-12) == 0.0  # before x0
    assert flat(0.0) == 0.0 and flat(L) == pytest.approx(0.0, abs=1e-18)
    assert flat(L / 2) == pytest.approx(d, rel=1e-15)
    s = np.linspace(0.0, flat.circumference, 20001, endpoint=False)
    z = flat.values(s)
    assert np.all(z >= 0.0)  # a dip: positive downward
    # the grid point nearest L/2 is within ds/2 of it: z drops by at most (pi ds / (2 L))^2 d
    ds = s[1] - s[0]
    assert d * (1 - (math.pi * ds / (2 * L)) ** 2) <= np.max(z) <= d
    assert np.all(z[s > L] == 0.0)
    inside = s <= L
    np.testing.assert_allclose(z[inside], 0.5 * d * (1 - np.cos(2 * np.pi * s[inside] / L)), rtol=0, atol=1e-18)
    assert all(flat(si) == zi for si, zi in zip(s[::50], z[::50]))  # values() is __call__


def test_flat_returns_every_revolution():
    f = WheelFlat(length=LENGTH, radius=RADIUS, x0=3.7)
    c = f.circumference
    assert c == pytest.approx(2 * math.pi * RADIUS, rel=1e-15)
    s = np.linspace(0.0, c, 997, endpoint=False)
    for n in (1, 2, 10, 1000):
        # rounding: x = 3.7 + s + n c and x - x0 carry a few ulps of x (up to 2.9 km) into s,
        # times the largest slope pi d / L of the dip
        atol = 4 * np.finfo(float).eps * (3.7 + (n + 1) * c) * math.pi * f.depth / LENGTH
        np.testing.assert_allclose(f.values(3.7 + s + n * c), f.values(3.7 + s), rtol=0, atol=atol)
    assert f(3.7 + c + LENGTH / 2) == pytest.approx(f.depth, rel=1e-12)
    assert f(3.7 - c + LENGTH / 2) == 0.0  # no flat before it first meets the rail


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"length": 0.0}, "`length`"),
        ({"length": -0.05}, "`length`"),
        ({"length": 3.0}, "`length`"),  # longer than the circumference 2.89 m
        ({"radius": 0.0}, "`radius`"),
        ({"radius": math.inf}, "`radius`"),
        ({"depth": 0.0}, "`depth`"),
        ({"depth": 0.03}, "`depth`"),  # > R/20 = 23 mm
        ({"length": 0.5}, "`depth`"),  # implied depth 34 mm > R/20
        ({"x0": math.nan}, "`x0`"),
    ],
)
def test_bad_flats_give_one_line_errors(kwargs, field):
    args = {"length": LENGTH, "radius": RADIUS, **kwargs}
    with pytest.raises(ValueError) as err:
        WheelFlat(**args)
    msg = str(err.value)
    assert field in msg and "\n" not in msg and " m" in msg


def test_threshold_formula(flat):
    v_c = impact_threshold_speed(flat, P0, M_WHEEL)
    # with d = L^2/(16 R) and P0 = m g: v_c = sqrt(8 g R)/pi = 1.913 m/s, independent of L
    assert v_c == pytest.approx(math.sqrt(8 * G * RADIUS) / math.pi, rel=1e-14)
    assert impact_threshold_speed(WheelFlat(0.02, RADIUS), P0, M_WHEEL) == pytest.approx(v_c, rel=1e-14)
    # the criterion itself, from the module's geometry: m z''(0+) = P0 at v_c, z'' = v^2 d2z/ds2
    # by a second difference just inside the leading edge (error ~ 2e-5 from cos(2 pi s/L) ~ 1)
    h = LENGTH * 1e-4
    s = 2 * h
    zss = (flat(s + h) - 2 * flat(s) + flat(s - h)) / h**2
    assert M_WHEEL * v_c**2 * zss == pytest.approx(P0, rel=1e-4)
    for field, args in (("`P0`", (0.0, M_WHEEL)), ("`m_wheel`", (P0, -1.0))):
        with pytest.raises(ValueError, match=field):
            impact_threshold_speed(flat, *args)


# --- the wheel on a rigid rail with Hertz contact -------------------------------------------------
def _passage(flat: WheelFlat, v: float, c_h: float = C_H, rtol: float = 1e-10) -> tuple[float, float]:
    """(min xi / xi0, max P / P0) over the flat's passage and the ringing after it.

    The run is split where the right-hand side is not smooth: at the flat's trailing edge
    (z'' jumps; the leading edge is t = 0) and at loss and regain of contact (P ~ xi^1.5 has
    an infinite second derivative at xi = 0; in flight w'' = g).  Extremes of xi are events
    xi' = 0, located to the integrator's accuracy.  max_step = T/20 of the contact period:
    successive extremes are T/2 apart, so no pair of them can fall inside one step and be
    missed, and DOP853 at rtol <= 1e-8 resolves each swing to far better than 1e-6.
    """
    d, L, k = flat.depth, flat.length, 2 * math.pi / flat.length
    xi0 = (P0 / c_h) ** (2.0 / 3.0)
    omega = math.sqrt(1.5 * c_h ** (2.0 / 3.0) * P0 ** (1.0 / 3.0) / M_WHEEL)  # linearised contact
    period = 2 * math.pi / omega
    t_flat = L / v
    t_end = t_flat + 2.0 * period + 2.0 * math.sqrt(2.0 * d / G)  # ringing, and any flight

    def z(t: float) -> float:
        return flat(v * t)  # the module's geometry, x0 = 0 at t = 0

    def dz(t: float) -> float:  # written out: d/dt of (d/2)(1 - cos(k v t)) on the flat
        return 0.5 * d * k * v * math.sin(k * v * t) if v * t <= L else 0.0

    def contact(t, y):
        xi = y[0] - z(t)
        return [y[1], G - c_h * max(xi, 0.0) ** 1.5 / M_WHEEL]

    def flight(t, y):
        return [y[1], G]

    def rate(t, y):  # xi'
        return y[1] - dz(t)

    def gap(t, y):  # xi
        return y[0] - z(t)

    gap.terminal = True
    ev_min = lambda t, y: rate(t, y)  # noqa: E731
    ev_max = lambda t, y: rate(t, y)  # noqa: E731
    ev_min.direction, ev_max.direction = 1.0, -1.0

    y, in_contact, xi_min, p_max = np.array([xi0, 0.0]), True, math.inf, 0.0
    for a, b in ((0.0, t_flat), (t_flat, t_end)):
        t = a
        while t < b:
            gap.direction = -1.0 if in_contact else 1.0
            sol = solve_ivp(
                contact if in_contact else flight, (t, b), y, method="DOP853", rtol=rtol,
                atol=rtol * xi0, max_step=period / 20, events=[ev_min, ev_max, gap],
            )
            for te, ye in zip(sol.t_events[0], sol.y_events[0]):
                xi_min = min(xi_min, (ye[0] - z(te)) / xi0)
            for te, ye in zip(sol.t_events[1], sol.y_events[1]):
                p_max = max(p_max, c_h * max(ye[0] - z(te), 0.0) ** 1.5 / P0)
            if sol.status == 1:  # contact lost or regained
                t, y, in_contact = sol.t_events[2][0], sol.y_events[2][0], not in_contact
                if not in_contact:
                    xi_min = min(xi_min, 0.0)
            else:
                t, y = b, sol.y[:, -1]
    return xi_min, p_max


def _loss_of_contact_speed(flat: WheelFlat, c_h: float) -> float:
    """The lowest speed [m/s] at which the contact force first reaches zero.

    min xi (negative once the wheel flies) is continuous in v but not monotone (the phase of
    the ringing against the flat matters), so it is scanned upward from 0.70 v_c in steps of
    0.01 v_c and the first sign change is refined by Brent's method (bisection-safe) to 1e-5 v_c.
    """
    v_c = impact_threshold_speed(flat, P0, M_WHEEL)
    f = lambda q: _passage(flat, q * v_c, c_h)[0]  # noqa: E731
    q_prev = 0.70
    assert f(q_prev) > 0.0  # contact kept at the start of the scan
    for q in np.arange(0.71, 1.0001, 0.01):
        if f(q) <= 0.0:
            return v_c * brentq(f, q_prev, q, xtol=1e-5)
        q_prev = q
    raise AssertionError("contact never lost up to v_c")


def test_static_wheel_stays_at_rest(flat):
    # a sanity check of the harness: at 0.05 v_c, z''_max = a = 0.0025 g and the force must stay
    # within P0 (1 -+ 2 a/g), the linear step-overshoot bound (here +-0.5 %), 1 % margin each way
    v = 0.05 * impact_threshold_speed(flat, P0, M_WHEEL)
    xi_min, p_max = _passage(flat, v)
    a = 2 * math.pi**2 * flat.depth * v**2 / flat.length**2
    assert xi_min > 0.99 * (1 - 2 * a / G) ** (2 / 3)
    assert p_max < 1.01 * (1 + 2 * a / G)


def test_hertz_wheel_leaves_the_rail_at_sqrt_three_fifths_of_the_rigid_threshold(flat):
    v_c = impact_threshold_speed(flat, P0, M_WHEEL)
    v_h = _loss_of_contact_speed(flat, C_H)
    # The rigid formula overestimates the safe speed by ~22 %: v_H = 0.784 v_c (measured).
    assert v_h < 0.85 * v_c
    # Against the slow-passage Hertz prediction sqrt(3/5) v_c: 3 % tolerance.  The shift comes
    # from r = Omega/omega ~ 0.2 at v_H: z'' = A cos(Omega t) decays during the swing and the
    # ringing meets the trailing edge at a v-dependent phase; measured +1.2 %, and it shrinks
    # with r (next test).
    assert v_h / (SQRT_3_5 * v_c) == pytest.approx(1.0, abs=0.03)


def test_stiffer_contact_converges_to_sqrt_three_fifths_not_to_the_rigid_threshold(flat):
    # C_H x 100: omega x 4.6, r ~ 0.04.  The threshold tends to sqrt(3/5) v_c (measured
    # +0.18 %), not to v_c: an undamped contact spring never reproduces the rigid constraint,
    # because its overshoot of the step in z'' does not depend on its stiffness.
    v_c = impact_threshold_speed(flat, P0, M_WHEEL)
    v_h = _loss_of_contact_speed(flat, 100.0 * C_H)
    assert v_h / (SQRT_3_5 * v_c) == pytest.approx(1.0, abs=0.005)


def test_peak_impact_force_converges_with_the_tolerance(flat):
    # 5 m/s = 2.6 v_c: the wheel flies over part of the flat and lands with ~27 P0 on the rigid
    # rail (no track compliance to soften it).  Tolerances: the global error of DOP853 scales
    # with rtol (measured 2e-6, 2e-8, 2e-10 at rtol 1e-6, 1e-8, 1e-10 against 1e-12); 1e-5 and
    # 1e-7 leave a factor ~500 for other machines' rounding.
    ref = _passage(flat, 5.0, rtol=1e-12)
    assert ref[0] < 0.0 and ref[1] > 10.0  # contact lost, then a hard landing
    p8, p10 = _passage(flat, 5.0, rtol=1e-8)[1], _passage(flat, 5.0, rtol=1e-10)[1]
    assert abs(p8 / ref[1] - 1) < 1e-5
    assert abs(p10 / ref[1] - 1) < 1e-7
    assert abs(p10 / ref[1] - 1) <= abs(p8 / ref[1] - 1) + 1e-12


def test_depth_limit_constant_is_a_small_fraction_of_the_radius():
    assert MAX_DEPTH_RATIO <= 0.05
    WheelFlat(length=0.1, radius=RADIUS, depth=MAX_DEPTH_RATIO * RADIUS)  # the limit is allowed
