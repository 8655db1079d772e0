"""Time stepping of the full coupled vehicle equations (not the paper's modal Eq. 13).

Newmark's average-acceleration rule (the trapezoidal rule: second order, A-stable, no
numerical damping) with the contact forces evaluated implicitly at the end of the step:

    M a1 + C v1 + K x1 = G - E P1,   P1_i = law(x1_wi - u1_i)   (one wheel: E = e_w)
    x1 = x0 + h v0 + h^2/4 (a0 + a1),  v1 = v0 + h/2 (a0 + a1)

The coupled equations are integrated as they are, so non-classical damping (the
paper's c1, c2) is handled exactly; modal data are in :mod:`vehicle_model.modal`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact import ImplicitContacts, contact_force, solve_implicit_contact, static_compression
from .linear import LinearVehicle
from .load import ExtraLoad
from .params import ContactLaw, ContactParams, InitialState, parse_enum


@dataclass(frozen=True, eq=False)
class VehicleState:
    """X = [x; v; a]: displacements [m], velocities [m/s] and accelerations [m/s^2]
    stacked; u [m] the rail input the state was computed with; P [N] the contact force
    at that instant (one wheel: floats; several: tuples, one value per wheel).  States
    are values: X is read-only and never changed in place."""

    X: np.ndarray
    u: float | tuple[float, ...]
    P: float | tuple[float, ...]

    def __post_init__(self) -> None:
        self.X.setflags(write=False)

    @classmethod
    def of(cls, x: np.ndarray, v: np.ndarray, a: np.ndarray, u, P) -> "VehicleState":  # noqa: ANN001
        return cls(np.concatenate((x, v, a)), _value(u), _value(P))

    @property
    def n(self) -> int:
        return self.X.size // 3

    @property
    def x(self) -> np.ndarray:
        return self.X[: self.n]

    @property
    def v(self) -> np.ndarray:
        return self.X[self.n : 2 * self.n]

    @property
    def a(self) -> np.ndarray:
        return self.X[2 * self.n :]

    def copy(self) -> "VehicleState":
        """A deep copy."""
        return VehicleState(self.X.copy(), self.u, self.P)


def _value(x) -> float | tuple[float, ...]:  # noqa: ANN001
    """A scalar as a float, several values as a tuple of floats."""
    if np.ndim(x) == 0:
        return float(x)
    return tuple(float(v) for v in np.asarray(x, dtype=float).ravel())


def _contacts(contact: ContactParams | tuple[ContactParams, ...], n: int) -> tuple[ContactParams, ...]:
    """One contact law per wheel: the same for all, or one each."""
    contacts = (contact,) * n if isinstance(contact, ContactParams) else tuple(contact)
    if len(contacts) != n or not all(isinstance(c, ContactParams) for c in contacts):
        raise ValueError(f"`contact` must be one ContactParams or one per wheel ({n}), got {contact!r}")
    return contacts


class NewmarkStepper:
    """Advance a :class:`VehicleState` by a step h [s]; the effective stiffness is
    factored once per distinct h.

    ``extra`` is an optional external load F(t) on one degree of freedom, taken at the
    step end like G and P: it shifts the prediction by a fixed vector times F, so without
    it (or with F = 0) every step is bit for bit what it was.  ``contact``: one law for
    every wheel, or one per wheel.  Several wheels: the forces solve the n-wheel implicit
    contact system (:func:`vehicle_model.contact.solve_implicit_contacts`).
    """

    def __init__(
        self, vehicle: LinearVehicle, contact: ContactParams | tuple[ContactParams, ...],
        extra: ExtraLoad | None = None,
    ) -> None:
        if extra is not None and extra.dof >= vehicle.n:
            raise ValueError(f"external load `dof` must be an index in 0..{vehicle.n - 1}, got {extra.dof}")
        self.contacts = _contacts(contact, vehicle.n_contacts)
        self.vehicle, self.contact, self.extra = vehicle, self.contacts[0], extra
        self._wheel = vehicle.wheel
        self._wheels = list(vehicle.wheels)
        self._multi = vehicle.n_contacts > 1
        self._factors: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
        self._load: dict[float, np.ndarray] = {}  # per h: change of [x1; v1; a1] per N of extra load
        # the prediction does not depend on the input: reuse it while a master iterates
        self._last: tuple[VehicleState, float, np.ndarray] | None = None

    def _factor(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Per-h matrices: [x1; v1; a1] = X_pred(x0, v0, a0) - sv * P1, affine in P1."""
        f = self._factors.get(h)
        if f is None:
            if not h > 0:
                raise ValueError(f"`h` must be > 0 s, got {h!r}")
            veh = self.vehicle
            M, C, n = veh.M, veh.C, veh.n
            k_inv = np.linalg.inv(veh.K + (2.0 / h) * C + (4.0 / (h * h)) * M)
            # x_pred = k_inv (G + M (4/h^2 x0 + 4/h v0 + a0) + C (2/h x0 + v0)) = g0 + S [x0; v0; a0]
            S = k_inv @ np.hstack([(4.0 / (h * h)) * M + (2.0 / h) * C, (4.0 / h) * M + C, M])
            g0 = k_inv @ veh.G
            # a = 4/h^2 (x1 - x0 - h v0) - a0 ;  v = v0 + h/2 (a0 + a)
            eye, zero = np.eye(n), np.zeros((n, n))
            A_x = (4.0 / (h * h)) * (S - np.hstack([eye, h * eye, zero])) - np.hstack([zero, zero, eye])
            V_x = np.hstack([zero, eye, 0.5 * h * eye]) + 0.5 * h * A_x
            T = np.vstack([S, V_x, A_x])  # X_pred = t0 + T X0
            t0 = np.concatenate([g0, 0.5 * h * (4.0 / (h * h)) * g0, (4.0 / (h * h)) * g0])
            if self._multi:  # x1 = x_pred - s_mat P1; S_ww the wheels' compliance matrix
                s_mat = k_inv @ veh.E
                sv = np.vstack([s_mat, (2.0 / h) * s_mat, (4.0 / (h * h)) * s_mat])
                f = (T, t0, sv, ImplicitContacts(self.contacts, s_mat[self._wheels]))
            else:
                s_vec = k_inv @ veh.e_w  # x1 = x_pred - s_vec * P1
                sv = np.concatenate([s_vec, (2.0 / h) * s_vec, (4.0 / (h * h)) * s_vec])
                f = (T, t0, sv, float(s_vec[veh.wheel]))
            self._factors[h] = f
            if self.extra is not None:
                f_vec = k_inv @ np.eye(n)[self.extra.dof]  # x1 = x_pred + f_vec * F1
                self._load[h] = np.concatenate([f_vec, (2.0 / h) * f_vec, (4.0 / (h * h)) * f_vec])
        return f

    def advance(self, state: VehicleState, u_end, t_end: float, h: float) -> VehicleState:  # noqa: ANN001
        """One step of length h [s] from ``state`` with rail input ``u_end`` [m] at its end
        (a float, or one value per wheel)."""
        T, t0, sv, s = self._factors[h] if h in self._factors else self._factor(h)
        last = self._last
        if last is not None and last[0] is state and last[1] == h:
            X_pred = last[2]
        else:
            X_pred = t0 + T @ state.X
            self._last = (state, h, X_pred)
        if self.extra is not None:
            F1 = self.extra.at(t_end)
            if F1 != 0.0:
                X_pred = X_pred + self._load[h] * F1  # a new array: the cached prediction stays
        if self._multi:  # plain floats for the few wheels: the same operations as on arrays
            u = (tuple(map(float, u_end)) if type(u_end) is tuple
                 else tuple(np.asarray(u_end, dtype=float).ravel().tolist()))
            if len(u) != len(self._wheels):
                raise ValueError(f"`u_end` must be {len(self._wheels)} rail displacements in m, got {u_end!r}")
            P = s.solve([X_pred.item(w) - ui for w, ui in zip(self._wheels, u)])
            return VehicleState(X_pred - sv @ np.array(P), u, tuple(P))
        P1 = solve_implicit_contact(self.contact, X_pred.item(self._wheel) - u_end, s)
        return VehicleState(X_pred - sv * P1, float(u_end), P1)


def _accelerations(vehicle: LinearVehicle, x: np.ndarray, v: np.ndarray, P: float) -> np.ndarray:
    rhs = vehicle.G - vehicle.K @ x - vehicle.C @ v - vehicle.e_w * P
    return np.linalg.solve(vehicle.M, rhs)


def rest_state(vehicle: LinearVehicle, contact: ContactParams, u0: float) -> VehicleState:
    """The paper's start: zero deflections and velocities, loads applied suddenly at t = 0.

    The wheel of a permanent contact starts on the rail surface (x_w = u0) with P = 0;
    the other laws give P from the initial compression -u0.
    """
    n = vehicle.n
    x = np.zeros(n)
    v = np.zeros(n)
    if contact.law is ContactLaw.PERMANENT:
        x[vehicle.wheel] = u0
        P = 0.0
    else:
        P = contact_force(contact, -u0)
    return VehicleState.of(x, v, _accelerations(vehicle, x, v, P), u0, P)


def static_state(vehicle: LinearVehicle, contact: ContactParams, u0: float) -> VehicleState:
    """Static equilibrium K x = G - e_w P with the wheel resting on the rail at u0 [m].

    The augmented system [K e_w; e_w^T 0] [x; P] = [G; x_w] gives P affine in the wheel
    position x_w = u0 + xi; the contact law then fixes xi (unique since dP/dxi <= 0).
    """
    n = vehicle.n
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = vehicle.K
    A[:n, n] = vehicle.e_w
    A[n, :n] = vehicle.e_w
    try:
        lu = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        raise ValueError("vehicle has no static equilibrium on the wheel: `K` with the wheel fixed "
                         "is singular") from None
    b = np.concatenate([vehicle.G, [u0]])
    sol0 = lu @ b
    dsol = lu[:, n]  # derivative of (x, P) with respect to the wheel position
    P_a, P_b = float(sol0[n]), float(dsol[n])
    if P_a <= 0.0:
        raise ValueError(f"vehicle has no static contact: the static wheel load {P_a:g} N is not > 0 N")
    xi = 0.0
    if contact.law is not ContactLaw.PERMANENT:
        # fixed point xi = compression(P_a + P_b xi); P_b <= 0, contraction in practice
        for _ in range(200):
            xi_new = static_compression(contact, max(P_a + P_b * xi, 0.0))
            if abs(xi_new - xi) <= 1e-15 * max(xi_new, 1e-300):
                xi = xi_new
                break
            xi = xi_new
    sol = sol0 + dsol * xi
    x = sol[:n].copy()
    zeros = np.zeros(n)
    return VehicleState.of(x, zeros, zeros, u0, float(sol[n]))


def _rest_state_multi(vehicle: LinearVehicle, contacts: tuple[ContactParams, ...], u0: np.ndarray) -> VehicleState:
    n = vehicle.n
    x, v = np.zeros(n), np.zeros(n)
    P = np.zeros(vehicle.n_contacts)
    for i, (w, c) in enumerate(zip(vehicle.wheels, contacts)):
        if c.law is ContactLaw.PERMANENT:
            x[w] = u0[i]
        else:
            P[i] = contact_force(c, -float(u0[i]))
    a = np.linalg.solve(vehicle.M, vehicle.G - vehicle.K @ x - vehicle.C @ v - vehicle.E @ P)
    return VehicleState.of(x, v, a, u0, P)


def _static_state_multi(vehicle: LinearVehicle, contacts: tuple[ContactParams, ...], u0: np.ndarray) -> VehicleState:
    """Static equilibrium K x = G - E P with every wheel resting on the rail at u0_i: the
    augmented system [K E; E^T 0] [x; P] = [G; x_w] gives P affine in the compressions
    xi (x_w = u0 + xi), and each wheel's law fixes its xi (a fixed point, as for one wheel)."""
    n, m = vehicle.n, vehicle.n_contacts
    A = np.zeros((n + m, n + m))
    A[:n, :n] = vehicle.K
    A[:n, n:] = vehicle.E
    A[n:, :n] = vehicle.E.T
    try:
        inv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        raise ValueError("vehicle has no static equilibrium on its wheels: `K` with the wheels fixed "
                         "is singular") from None
    sol0 = inv @ np.concatenate([vehicle.G, u0])
    dsol = inv[:, n:]  # derivative of (x, P) with respect to the wheel positions
    P_a, P_b = sol0[n:], dsol[n:]
    if np.any(P_a <= 0.0):
        raise ValueError(f"vehicle has no static contact: static wheel loads {P_a.tolist()} N are not all > 0 N")
    xi = np.zeros(m)
    for _ in range(500):
        P = np.maximum(P_a + P_b @ xi, 0.0)
        xi_new = np.array([static_compression(c, float(p)) for c, p in zip(contacts, P)])
        if np.all(np.abs(xi_new - xi) <= 1e-15 * np.maximum(np.abs(xi_new), 1e-300)):
            xi = xi_new
            break
        xi = xi_new
    sol = sol0 + dsol @ xi
    zeros = np.zeros(n)
    return VehicleState.of(sol[:n].copy(), zeros, zeros, u0, sol[n:])


def initial_state(
    vehicle: LinearVehicle, contact: ContactParams | tuple[ContactParams, ...], initial: InitialState, u0=0.0,  # noqa: ANN001
) -> VehicleState:
    """Initial state for ``initial`` (rest or static, Enum or its string value) on a rail
    at displacement u0 [m] (one value per wheel for several)."""
    static = parse_enum(InitialState, "initial", initial) is InitialState.STATIC
    if vehicle.n_contacts > 1:
        contacts = _contacts(contact, vehicle.n_contacts)
        u = np.broadcast_to(np.asarray(u0, dtype=float), (vehicle.n_contacts,)).copy()
        return (_static_state_multi if static else _rest_state_multi)(vehicle, contacts, u)
    contact = _contacts(contact, 1)[0]
    return static_state(vehicle, contact, u0) if static else rest_state(vehicle, contact, u0)
