"""The pole–residue model of a track receptance, its fit and its exact stepping.

A receptance alpha(Omega) [m/N] is modelled by a stable, strictly proper rational function,

    alpha(Omega) ~ sum_j r_j / (i Omega - p_j),   h(t) ~ sum_j r_j e^{p_j t},   Re p_j < 0,

one pole per conjugate pair (its conjugate implied, ``mult`` = 2) or real (``mult`` = 1):
:class:`PoleResidueFit`.  The poles come from relaxed vector fitting (Gustavsen & Semlyen
1999; Gustavsen 2006, :func:`relocate_poles`), the residues from a least-squares fit with
two exact linear constraints, sum r_j = 0 (h(0) = 0: no instantaneous compliance) and
sum -r_j/p_j = alpha(0) (:func:`constrained_residues`).  Each pole is a first-order mode
x' = p x + P(t); with P linear over a step (first-order hold) the modes are advanced
exactly (exponential integrator, phi-functions: :func:`foh_coefficients`).

Used by the self term (:mod:`track_model.realisation`) and by the couplings between
contacts (:mod:`track_model.multi_contact`) alike.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from .params import check_positive


# -- relaxed vector fitting ---------------------------------------------------------------------
def _basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Real-coefficient partial fractions: 1/(s-a) (real a) or the pair
    1/(s-a) + 1/(s-a*), i/(s-a) - i/(s-a*) (complex a, Im a > 0)."""
    cols = []
    for a in poles:
        if a.imag == 0.0:
            cols.append(1.0 / (s - a.real))
        else:
            u, w = 1.0 / (s - a), 1.0 / (s - np.conj(a))
            cols += [u + w, 1j * (u - w)]
    return np.array(cols).T


def _split_poles(z: np.ndarray) -> np.ndarray:
    """Stable poles (unstable ones reflected), one per conjugate pair, real ones exact."""
    z = np.where(z.real > 0, -np.conj(z), z)
    real = z[np.abs(z.imag) <= 1e-10 * np.abs(z)].real
    cplx = z[z.imag > 1e-10 * np.abs(z)]
    return np.concatenate((real.astype(complex), cplx))


def relocate_poles(s: np.ndarray, f: np.ndarray, poles: np.ndarray, p_max: float) -> np.ndarray:
    """One relaxed vector-fitting pass: poles -> zeros of the weighting function sigma.

    Poles beyond |p| = p_max (outside the data, where nothing pins them) are pulled back
    to that radius; unclipped they drift to ~1e10 rad/s and spoil the sum r = 0 constraint.
    """
    phi = _basis(s, poles)
    n, ns = phi.shape[1], s.size
    m = np.hstack((phi, -f[:, None] * phi, -f[:, None]))
    rows = np.vstack((m.real, m.imag))
    relax = np.concatenate((np.zeros(n), phi.real.sum(axis=0), [ns]))  # Re sum sigma = ns
    scale = np.linalg.norm(f) / ns
    rows = np.vstack((rows, scale * relax))
    rhs = np.concatenate((np.zeros(2 * ns), [scale * ns]))
    norms = np.linalg.norm(rows, axis=0)
    norms[norms == 0] = 1.0
    x = np.linalg.lstsq(rows / norms, rhs, rcond=None)[0] / norms
    c_sig, d_sig = x[n : 2 * n], x[-1]
    if abs(d_sig) < 1e-8:
        d_sig = math.copysign(1e-8, d_sig)
    a_mat = np.zeros((n, n))
    b_vec = np.zeros(n)
    i = 0
    for a in poles:  # real state-space form of the basis
        if a.imag == 0.0:
            a_mat[i, i], b_vec[i] = a.real, 1.0
            i += 1
        else:
            a_mat[i : i + 2, i : i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b_vec[i] = 2.0
            i += 2
    z = np.linalg.eigvals(a_mat - np.outer(b_vec, c_sig) / d_sig)
    return _split_poles(np.where(np.abs(z) > p_max, z * (p_max / np.abs(z)), z))


def constrained_residues(s: np.ndarray, f: np.ndarray, poles: np.ndarray, a0: float) -> np.ndarray:
    """Least-squares residues subject to sum r = 0 and sum -r/p = a0 (KKT system)."""
    phi = _basis(s, poles)
    rows = np.vstack((phi.real, phi.imag))
    rhs = np.concatenate((f.real, f.imag))
    con = []
    for a in poles:
        if a.imag == 0.0:
            con.append([1.0, -1.0 / a.real])
        else:  # r = c1 + i c2 on a and its conjugate on a*
            inv = 1.0 / a
            con += [[2.0, -2.0 * inv.real], [0.0, 2.0 * inv.imag]]
    con = np.array(con).T
    norms = np.linalg.norm(rows, axis=0)
    rs, cs = rows / norms, con / norms
    kkt = np.block([[rs.T @ rs, cs.T], [cs, np.zeros((2, 2))]])
    sol = np.linalg.lstsq(kkt, np.concatenate((rs.T @ rhs, [0.0, a0])), rcond=None)[0]
    c = sol[: phi.shape[1]] / norms
    out, i = [], 0
    for a in poles:
        if a.imag == 0.0:
            out.append(complex(c[i]))
            i += 1
        else:
            out.append(complex(c[i], c[i + 1]))
            i += 2
    return np.array(out)


# -- the pole–residue model ------------------------------------------------------------------------
def frozen(x: np.ndarray) -> np.ndarray:
    """A read-only copy of x (the arrays of a fit are values)."""
    x = np.array(x)
    x.flags.writeable = False
    return x


_ARRAYS = ("poles", "residues", "mult")  # the model's arrays; a subclass adds float fields


@dataclass(frozen=True, eq=False)
class PoleResidueFit:
    """alpha(Omega) ~ sum_j r_j/(i Omega - p_j) + (conjugate term where mult_j = 2) [m/N];
    h(t) = sum_j mult_j Re(r_j e^{p_j t}) (module docstring).

    poles     p_j [rad/s], Re < 0, one per conjugate pair (Im > 0) or real
    residues  r_j [m/(N s)]
    mult      2 for a pair (the conjugate is implied), 1 for a real pole

    A subclass adds what the fit is of, as float fields
    (:class:`track_model.realisation.ReceptanceFit`, :class:`track_model.multi_contact.OffsetFit`);
    :meth:`to_arrays` and :meth:`from_arrays` carry them in field order.
    """

    poles: np.ndarray
    residues: np.ndarray
    mult: np.ndarray

    def receptance(self, Omega: np.ndarray | complex) -> np.ndarray:
        """Fitted alpha at Omega [rad/s] (complex allowed)."""
        s = 1j * np.asarray(Omega, dtype=complex)[..., None]
        p, r = self.poles, self.residues
        both = r / (s - p) + np.where(self.mult == 2, np.conj(r) / (s - np.conj(p)), 0.0)
        return both.sum(axis=-1)

    def impulse_response(self, t: np.ndarray | float) -> np.ndarray:
        """Fitted h(t) [m/(N s)], t >= 0."""
        t = np.asarray(t, dtype=float)[..., None]
        return (self.mult * (self.residues * np.exp(self.poles * t)).real).sum(axis=-1)

    def step_response(self, t: np.ndarray | float) -> np.ndarray:
        """Fitted int_0^t h [m/N]; tends to alpha(0) (``alpha0``, or ``static`` off the load)."""
        t = np.asarray(t, dtype=float)[..., None]
        g = self.residues * np.expm1(self.poles * t) / self.poles
        return (self.mult * g.real).sum(axis=-1)

    @classmethod
    def _scalar_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.name not in _ARRAYS)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays (e.g. for ``np.savez``): poles, residues, mult and "scalars", the float
        fields in their order; :meth:`from_arrays` gives the fit back exactly."""
        scalars = np.array([getattr(self, name) for name in self._scalar_names()], dtype=float)
        return {"poles": self.poles, "residues": self.residues, "mult": self.mult, "scalars": scalars}

    @classmethod
    def from_arrays(cls, data: Mapping[str, np.ndarray]) -> PoleResidueFit:
        """The fit of :meth:`to_arrays` (any mapping of arrays, e.g. an NpzFile); ``ValueError``
        if the arrays do not make a stable fit of this class."""
        poles = np.asarray(data["poles"], dtype=complex)
        residues = np.asarray(data["residues"], dtype=complex)
        mult = np.asarray(data["mult"], dtype=float)
        scalars = np.asarray(data["scalars"], dtype=float)
        names = cls._scalar_names()
        if not (poles.ndim == 1 and poles.shape == residues.shape == mult.shape
                and scalars.shape == (len(names),) and np.all(poles.real < 0)
                and np.all(np.isin(mult, (1.0, 2.0))) and np.all(np.isfinite(residues))
                and np.all(np.isfinite(scalars))):
            raise ValueError(f"the arrays do not hold a stable {cls.__name__}")
        values = dict(zip(names, (float(x) for x in scalars)))
        return cls(frozen(poles), frozen(residues), frozen(mult), **values)


# -- exact first-order-hold stepping ------------------------------------------------------
def phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi1 = (e^z - 1)/z and phi2 = (e^z - 1 - z)/z^2; Taylor series for |z| < 0.5."""
    small = np.abs(z) < 0.5
    zs = np.where(small, z, 0.0)
    p1, p2 = np.zeros_like(z), np.zeros_like(z)
    t1, t2 = np.ones_like(z), np.full_like(z, 0.5)
    for j in range(20):  # z^j/(j+1)!, z^j/(j+2)!; remainder < 0.5^20/21! ~ 1e-26
        p1, p2 = p1 + t1, p2 + t2
        t1, t2 = t1 * zs / (j + 2), t2 * zs / (j + 3)
    zb = np.where(small, 1.0, z)
    e = np.exp(zb)
    return np.where(small, p1, (e - 1.0) / zb), np.where(small, p2, (e - 1.0 - zb) / (zb * zb))


#: Step sizes whose coefficients a response keeps; steps are usually constant.
_MAX_STEPS = 16


def foh_coefficients(
    poles: np.ndarray, h: float, cache: dict
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(E, G0, G1) of the modes x_j' = p_j x_j + P: x(t+h) = E x + G0 P(t) + G1 P(t+h), exact
    for P linear over the step (first-order hold): E = e^z, G0 = h (phi1 - phi2)(z),
    G1 = h phi2(z), z = p h.  Kept in ``cache`` by h (cleared past _MAX_STEPS entries)."""
    key = float(h)
    coeffs = cache.get(key)
    if coeffs is None:
        check_positive("h", key, "s")
        z = poles * key
        phi1, phi2 = phi12(z)
        coeffs = (np.exp(z), key * (phi1 - phi2), key * phi2)
        if len(cache) >= _MAX_STEPS:
            cache.clear()
        cache[key] = coeffs
    return coeffs
