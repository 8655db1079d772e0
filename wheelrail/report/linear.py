"""Linearised wheel-rail force response to a harmonic irregularity: why contact is or is
not lost.

Linearise the contact at the static load (Hertz: k_H = 1.5 C_H^(2/3) P0^(1/3), the
derivative of P = C_H xi^(3/2) at the static compression).  For z = Z e^{i Omega t},
with w0 = alpha_r P (track, positive down), w1 = -alpha_w P (the wheel is pushed up by
P) and P = k_H (w1 - w0 - z) (Eq. 16-17 linearised):

    P = -Z / (alpha_w(Omega) + alpha_r(Omega) + 1/k_H) = -Z T(Omega),

alpha_w = [(K + i Omega C - Omega^2 M)^-1]_ww the vehicle's point receptance at the wheel
(time convention e^{i Omega t}, as the track's), alpha_r = alpha(0; v) for the
quasi-static track (Eq. 5) or alpha(Omega; v) (the moving Green's function) for the
dynamic one.  The corrugation of Eq. 18 is a mean offset -e/2 plus a harmonic of
amplitude e/2 at Omega = 2 pi v / wavelength; its harmonic alone unloads the wheel fully
when (e/2)|T| >= P0, i.e. from the depth e_harm = 2 P0 / |T(Omega)|.
"""
from __future__ import annotations

import math

import numpy as np

from track_model.green import alpha_array
from track_model.receptance import alpha0

from ..model.scenario import Scenario

#: Frequency band searched for the wheel-track resonance [Hz]: above the sprung-mass
#: modes of Table 1 (body bounce ~1 Hz, bogie ~9 Hz), up to beyond the contact resonance.
RESONANCE_BAND_HZ = (15.0, 5000.0)


def hertz_stiffness(scenario: Scenario) -> float:
    """Contact stiffness at the static load [N/m]: Hertz linearised at P0, or k_c."""
    if scenario.contact.law == "hertz":
        return 1.5 * scenario.contact.C_H ** (2.0 / 3.0) * scenario.P0 ** (1.0 / 3.0)
    if scenario.contact.law == "linear":
        return scenario.contact.k_c
    return math.inf


def wheel_receptance(scenario: Scenario, Omega: np.ndarray) -> np.ndarray:
    """alpha_w(Omega) [m/N] of the free vehicle at the wheel degree of freedom."""
    veh = scenario.vehicle.linear
    e = veh.e_w
    out = np.empty(np.shape(Omega), dtype=complex)
    for i, om in enumerate(np.ravel(Omega)):
        Z = veh.K + 1j * om * veh.C - om * om * veh.M
        out.flat[i] = e @ np.linalg.solve(Z, e)
    return out


def track_receptance(scenario: Scenario, Omega: np.ndarray) -> np.ndarray:
    """alpha_r(Omega) [m/N]: alpha(0; v) (quasi-static) or alpha(Omega; v) (dynamic)."""
    p = scenario.track.params
    if scenario.track.track_model == "quasi-static":
        return np.full(np.shape(Omega), alpha0(p, scenario.track.speed), dtype=complex)
    return alpha_array(p, scenario.track.speed, np.asarray(Omega, dtype=float))


def force_transfer(scenario: Scenario, Omega: np.ndarray) -> np.ndarray:
    """T(Omega) = 1 / (alpha_w + alpha_r + 1/k_H) [N/m]; P = -T z."""
    Omega = np.asarray(Omega, dtype=float)
    return 1.0 / (wheel_receptance(scenario, Omega) + track_receptance(scenario, Omega)
                  + 1.0 / hertz_stiffness(scenario))


def resonance(scenario: Scenario, n: int = 4000) -> dict[str, float]:
    """The peak of |T| over RESONANCE_BAND_HZ: frequency [Hz], |T| [N/m] and the
    corrugation wavelength v/f [m] that would excite it."""
    f = np.geomspace(*RESONANCE_BAND_HZ, n)
    T = np.abs(force_transfer(scenario, 2.0 * np.pi * f))
    i = int(np.argmax(T))
    return {"frequency_hz": float(f[i]), "T_abs": float(T[i]), "wavelength_m": scenario.track.v / float(f[i])}


def harmonic_estimate(scenario: Scenario, wavelength: float) -> dict[str, float]:
    """The linear estimate for a corrugation of ``wavelength`` [m] and depth scenario.irregularity.e."""
    f = scenario.track.v / wavelength
    Om = np.array([2.0 * np.pi * f])
    T = abs(complex(force_transfer(scenario, Om)[0]))
    a_r = complex(track_receptance(scenario, Om)[0])
    a0 = alpha0(scenario.track.params, scenario.track.speed)
    return {
        "wavelength_m": wavelength,
        "frequency_hz": f,
        "alpha_r_over_alpha0": abs(a_r) / a0,
        "alpha_r_phase_deg": math.degrees(math.atan2(a_r.imag, a_r.real)),
        "alpha_w_m_per_N": abs(complex(wheel_receptance(scenario, Om)[0])),
        "T_N_per_m": T,
        "dP_over_P0": 0.5 * scenario.irregularity.e * T / scenario.P0,
        "e_harm_mm": 2.0 * scenario.P0 / T * 1e3,
    }


def transfer_curve(scenario: Scenario, f_hz: np.ndarray) -> np.ndarray:
    """|T(2 pi f)| [N/m] on ``f_hz`` (for the report's figure)."""
    return np.abs(force_transfer(scenario, 2.0 * np.pi * np.asarray(f_hz, dtype=float)))
