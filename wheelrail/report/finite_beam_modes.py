"""The long finite beam's modes and their trapezoidal stepping, for the monolithic Fig. 5
reference of :mod:`wheelrail.report.finite_beam` (its docstring gives the equations).

Nothing from the package's physics is imported: only :class:`track_model.params.TrackParams`
for the parameter values.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
from scipy import integrate

from track_model.params import TrackParams


def track_constants(params: TrackParams) -> Tuple[float, float, float, float, float]:
    """(EI [N m^2], K1 [N], K0 [N/m^2], c [N s/m^2], rho [kg/m]) from the raw parameters."""
    return (
        float(params.E) * float(params.I),
        float(params.G_P) * float(params.H_P),
        float(params.K0),
        float(params.c),
        float(params.rho),
    )


def residual_flexibility(params: TrackParams, length: float, n_modes: int) -> float:
    """Quasi-static flexibility [m/N] of the modes n > n_modes at a point far from the ends.

    R = (2/L) sum_{n > N} sin^2(k_n x) / s_n; the x-average of sin^2 is 1/2 and the sum over the
    (uniform, spacing pi/L) wavenumbers is replaced by its midpoint integral
    (1/pi) int_{k_N + pi/(2L)}^inf dk / (EI k^4 + K1 k^2 + K0).
    """
    EI, K1, K0, _, _ = track_constants(params)
    k_lo = (n_modes + 0.5) * math.pi / length
    val = integrate.quad(
        lambda k: 1.0 / ((EI * k * k + K1) * k * k + K0), k_lo, np.inf, epsabs=0.0, epsrel=1e-12
    )[0]
    return val / math.pi


# --------------------------------------------------------------------------------------
# The monolithic trapezoidal integrator
# --------------------------------------------------------------------------------------
def trapezoid_coefficients(
    params: TrackParams, L: float, n_modes: int, h: float
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The modes' wavenumbers k [1/m] and the trapezoidal step's coefficients of
    :func:`trapezoid_run` (T0 of q_j, T1 of q'_j, E of phi P incl. 2/L; rows q, q')."""
    EI, K1, K0, c, rho = track_constants(params)
    k = np.arange(1, n_modes + 1, dtype=float) * (math.pi / L)
    s = (EI * k * k + K1) * k * k + K0
    om2 = s / rho
    gam = c / rho
    D = 1.0 + 0.5 * h * gam + 0.25 * h * h * om2
    T0 = np.empty((2, n_modes))  # coefficients multiplying q_j
    T1 = np.empty((2, n_modes))  # coefficients multiplying q'_j
    E = np.empty((2, n_modes))  # coefficients multiplying phi*P (contains 2/L)
    T0[0] = (1.0 + 0.5 * h * gam - 0.25 * h * h * om2) / D
    T0[1] = -h * om2 / D
    T1[0] = h / D
    T1[1] = (1.0 - 0.5 * h * gam - 0.25 * h * h * om2) / D
    E[0] = (2.0 / L) * h * h / (4.0 * rho * D)
    E[1] = (2.0 / L) * h / (2.0 * rho * D)
    return k, T0, T1, E


def trapezoid_run(
    params: TrackParams,
    v: float,
    m1: float,
    k1: float,
    c1: float,
    g: float,
    n_steps: int,
    dt: float,
    length: float,
    n_modes: int,
    x_start: float,
    static_correction: bool,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One trapezoidal run; returns (w0 [m], w1 [m], P [N]) at t_j = j dt, j = 0..n_steps.

    Per mode, x = (q, q') obeys x' = A x + B F with A = [[0, 1], [-s/rho, -c/rho]],
    B = [0, 1/rho], F = (2/L) phi P.  The trapezoidal rule gives
    x_{j+1} = T x_j + S (F_j + F_{j+1}) with T = (I - hA/2)^{-1} (I + hA/2),
    S = (I - hA/2)^{-1} (h/2) B, written out below (D = det(I - hA/2)).
    """
    h = dt
    L = length
    k, T0, T1, E = trapezoid_coefficients(params, L, n_modes, h)
    e1 = E[0]
    R = residual_flexibility(params, L, n_modes) if static_correction else 0.0

    # phi(t_j) = Im exp(i k (x_s + v t_j)) by rotation, resynchronised periodically.
    theta0 = k * x_start
    kvh = k * (v * h)
    rot = np.exp(1j * kvh)
    z = np.exp(1j * theta0)

    X = np.zeros((2, n_modes))  # (q, q') at t_j
    Xf = np.empty_like(X)
    buf = np.empty_like(X)
    phiP = np.zeros(n_modes)  # phi(t_j) * P_j
    tmp = np.empty(n_modes)

    w0_out, w1_out, P_out = (np.zeros(n_steps + 1) for _ in range(3))

    w1 = w1d = 0.0
    a1 = g  # m1 w1'' = m1 g - P with P(0) = 0
    u = ud = 0.0  # w1 - w0 and its trapezoidal derivative
    kappa = k1 + 2.0 * c1 / h
    h2_4m = 0.25 * h * h / m1

    for j in range(n_steps):
        # phi at t_{j+1}
        if (j + 1) % 2048 == 0:
            z = np.exp(1j * (theta0 + kvh * (j + 1)))
        else:
            z *= rot
        phi = z.imag
        _predict(T0, T1, E, X, phiP, Xf, buf)  # the modal state at t_{j+1} without the new load
        a0 = float(phi @ Xf[0])
        np.multiply(e1, phi, out=tmp)
        b = float(phi @ tmp) + R  # w0_{j+1} = a0 + b P_{j+1}
        # oscillator: w1_{j+1} = w1f - h^2/(4 m1) P_{j+1}
        w1f = w1 + h * w1d + 0.25 * h * h * (a1 + g)
        # P = kappa u_{j+1} - c1 (2 u_j / h + u'_j),  u_{j+1} = w1_{j+1} - w0_{j+1}
        dterm = c1 * (2.0 * u / h + ud)
        P = (kappa * (w1f - a0) - dterm) / (1.0 + kappa * (h2_4m + b))
        # back-substitute
        np.multiply(phi, P, out=phiP)
        np.multiply(E, phiP, out=buf)
        np.add(Xf, buf, out=X)
        a1_new = g - P / m1
        w1d += 0.5 * h * (a1 + a1_new)
        a1 = a1_new
        w1 = w1f - h2_4m * P
        w0 = a0 + b * P
        u_new = w1 - w0
        ud = 2.0 * (u_new - u) / h - ud
        u = u_new
        w0_out[j + 1] = w0
        w1_out[j + 1] = w1
        P_out[j + 1] = P
    return w0_out, w1_out, P_out


def _predict(T0: np.ndarray, T1: np.ndarray, E: np.ndarray, X: np.ndarray, phiP: np.ndarray,
             Xf: np.ndarray, buf: np.ndarray) -> None:
    """Xf = T0 q_j + T1 q'_j + E phi_j P_j (rows q, q'): the trapezoidal step without the new
    load, in place (``buf`` scratch)."""
    np.multiply(T0, X[0], out=Xf)
    np.multiply(T1, X[1], out=buf)
    Xf += buf
    np.multiply(E, phiP, out=buf)
    Xf += buf
