"""The vector safeguard of the coupling (wheelrail.cosim.coupling.safeguards.Safeguarded) on the
loop the master solves at a step with several wheels, written out here independently:

    rail (quasi-static, the offset receptance matrix A):   u = A P
    wheel i (implicit Newmark step, compliance s_i):       P_i = C_H max(0, d_i - u_i - s_i P_i)^1.5

F(P) is the forces the wheels return for the rail loaded by P; the root P = F(P) is unique (the
loop is monotone) and is found here by enumerating the contact sets: for each set the smooth
system is solved by Newton's method, and the set whose solution is consistent (every wheel in it
compressed, every other not) is the root.  Hypothesis draws bogie- and car-like layouts and gaps
d_i that put some wheels just at the edge of contact, the hard case (a wheel's map is flat at 0
on one side of its root).  The scheme reports the rail displacements of every evaluation to the
safeguard (``observe``), as wheelrail's Gauss-Seidel scheme does.
"""
from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from track_model.offset_receptance import receptance_matrix
from track_model.params import TrackParams
from wheelrail.cosim.coupling.convergence import ConvergenceMeasure
from wheelrail.cosim.coupling.safeguards import Safeguarded
from wheelrail.cosim.coupling.updates import IQNILS

C_H = 98.92e9
S_WHEEL = 4 * (8e-5) ** 2 / (4 * 1125.0)  # h^2/(4 m): a wheelset's compliance over one 8e-5 s step
LAYOUTS = {2: (0.0, 2.5), 3: (0.0, 2.5, 18.0), 4: (0.0, 2.5, 18.0, 20.5)}


def _wheel_force(d: float, s: float) -> float:
    """P = C_H max(0, d - s P)^1.5 for one wheel on a fixed rail (y = sqrt(xi): C_H s y^3 + y^2 = d)."""
    if d <= 0:
        return 0.0
    a, y = s * C_H, min(np.sqrt(d), np.cbrt(d / (s * C_H)))
    for _ in range(100):
        f, df = (a * y + 1) * y * y - d, y * (3 * a * y + 2)
        y_new = y - f / df
        if abs(y_new - y) <= 1e-16 * y:
            break
        y = y_new
    return C_H * y**3


def loop_map(A: np.ndarray, d: np.ndarray):
    def F(P: np.ndarray) -> np.ndarray:
        u = A @ P
        return np.array([_wheel_force(d[i] - u[i], S_WHEEL) for i in range(d.size)])
    return F


def reference_root(A: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The root by contact-set enumeration (Newton on each set's smooth system)."""
    n = d.size
    for size in range(n, -1, -1):
        for active in itertools.combinations(range(n), size):
            idx = list(active)
            P = np.zeros(n)
            if idx:
                P[idx] = 1e5
                for _ in range(200):
                    xi = d - A @ P - S_WHEEL * P
                    xa = np.maximum(xi[idx], 1e-30)
                    R = P[idx] - C_H * xa**1.5
                    J = np.eye(len(idx)) + 1.5 * C_H * np.sqrt(xa)[:, None] * (A[np.ix_(idx, idx)]
                                                                                + S_WHEEL * np.eye(len(idx)))
                    step = np.linalg.solve(J, R)
                    P[idx] -= step
                    P[idx] = np.maximum(P[idx], 0.0)
                    if np.max(np.abs(step)) <= 1e-13 * max(1.0, np.max(np.abs(P))):
                        break
            xi = d - A @ P - S_WHEEL * P
            inside = all(xi[i] > 0 for i in idx) and all(xi[i] <= 0 for i in range(n) if i not in idx)
            if inside and np.allclose(P, loop_map(A, d)(P), rtol=1e-9, atol=1e-6):
                return P
    raise AssertionError("no consistent contact set")


def _learnt(update: Safeguarded, A: np.ndarray, rng: np.random.Generator) -> Safeguarded:
    """As after a few steps of a run: the scheme has reported the track's response (pairs of
    evaluations within a step), from which the safeguard learns u = A P + c."""
    n = A.shape[0]
    for _ in range(n + 1):
        update.begin_step()
        for _ in range(2):
            x = rng.uniform(0.0, 2e5, n)
            update.observe(x, A @ x)
    return update


@settings(max_examples=100, deadline=None)
@given(n=st.sampled_from([2, 3, 4]), v=st.sampled_from([0.0, 50.0, 100.0]), seed=st.integers(0, 2**31 - 1))
def test_safeguarded_iqn_finds_the_root_with_wheels_at_the_edge_of_contact(n, v, seed) -> None:
    """From a predictor off by up to 10 % of the static load, about half of the wheels near
    lift-off, at rtol = 1e-10: converged within the master's 50 iterations, to the enumerated
    root (to the convergence tolerance times the loop gain ~ 100: 1e-6 of the force scale).
    Measured over 150 draws at v = 100 m/s: mean 9.3 / 9.1 / 9.4 and max 28 / 23 / 32 iterations
    for 2 / 3 / 4 wheels (one wheel with the scalar bracket: mean 12.9, max 30); from 50 % off,
    mean 18 / 16 / 20 (max 55 / 54 / 103)."""
    rng = np.random.default_rng(seed)
    A = receptance_matrix(TrackParams(), v, LAYOUTS[n])
    P_static = 98.1e3
    gap = (A @ np.full(n, P_static)) + S_WHEEL * P_static + (P_static / C_H) ** (2 / 3)  # all on, P0 each
    d = gap * (1 + 0.3 * rng.standard_normal(n))
    edge = rng.random(n) < 0.5
    d[edge] = (A @ np.full(n, P_static))[0] * rng.uniform(0.3, 1.0, edge.sum())  # near lift-off
    F, P_ref = loop_map(A, d), reference_root(A, d)
    measure = ConvergenceMeasure(1e-10, (1e-6,) * n)
    update = _learnt(Safeguarded(IQNILS(reuse=4)), A, rng)
    update.begin_step()
    x = np.maximum(P_ref + 0.1 * P_static * rng.uniform(-1, 1, n), 0.0)
    for _ in range(50):
        update.observe(x, A @ x)  # what the scheme reports: the track's rail displacements
        x_t = F(x)
        if measure.measure(x, x_t)[1]:
            break
        x = update.update(x, x_t)
    else:
        raise AssertionError(f"no convergence in 50 iterations from {x} (root {P_ref})")
    assert np.max(np.abs(x - P_ref)) <= 1e-6 * max(P_static, np.max(P_ref))


def test_the_track_model_is_learnt_exactly() -> None:
    """u = A P + c is affine within a step: pairs of evaluations give A to rounding."""
    from wheelrail.cosim.coupling.safeguards import _TrackModel

    A = receptance_matrix(TrackParams(), 100.0, LAYOUTS[4])
    model, rng = _TrackModel(4), np.random.default_rng(3)
    for step in range(3):
        model.begin_step()
        c = rng.uniform(-1e-3, 1e-3, 4)  # another step: another offset
        for _ in range(3):
            x = rng.uniform(0.0, 2e5, 4)
            model.observe(x, A @ x + c)
    assert model.A is not None
    assert np.max(np.abs(model.A - A)) <= 1e-9 * np.abs(A).max()
