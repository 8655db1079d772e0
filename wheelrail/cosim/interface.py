"""The per-contact coupling interface: the names of what the track and the vehicle exchange.

One contact: the vehicle outputs the contact force P and its displacements w[1..n]; the
track takes P and outputs w0 (rail deflection), z (irregularity) and u_rail = w0 + z, which
the vehicle takes.  Several contacts: the FMI arrays P[i], w0[i], z[i], u_rail[i], wheel i
at x = v t - a_i.  Every subsystem, FMU variable table (:mod:`wheelrail.model.fmu_variables`,
which adds the units, causalities and descriptions), interface check and SSP connection
takes its names from here.  The physics models (:mod:`track_model.track`,
:mod:`vehicle_model.vehicle`) give their outputs in this order; they are independent
packages, so the names that join them live in the lowest layer that sees both.
"""
from __future__ import annotations

import re
from functools import cache

#: The contact force [N] (vehicle output, track input).
FORCE = "P"
#: The rail surface displacement under the wheel [m] (track output, vehicle input).
RAIL = "u_rail"
#: The track's outputs per contact, in the order the track model gives them.
TRACK_OUTPUTS = ("w0", "z", RAIL)
#: The vehicle's displacement outputs w[1..n] (an FMI array whatever the number of contacts).
DISPLACEMENT = "w"

_INDEXED = re.compile(r"(\w+)\[(\d+)\]")


@cache
def per_contact(name: str, n_contacts: int) -> tuple[str, ...]:
    """``name`` for one contact, the FMI array ``name[1]..name[n]`` for several."""
    return (name,) if n_contacts == 1 else tuple(f"{name}[{i}]" for i in range(1, n_contacts + 1))


def force_names(n_contacts: int) -> tuple[str, ...]:
    """The contact forces: P, or P[1..n]."""
    return per_contact(FORCE, n_contacts)


def rail_names(n_contacts: int) -> tuple[str, ...]:
    """The rail displacements under the wheels: u_rail, or u_rail[1..n]."""
    return per_contact(RAIL, n_contacts)


@cache
def track_output_names(n_contacts: int) -> tuple[str, ...]:
    """The track's outputs: w0, z, u_rail; for several contacts all w0[i], then all z[i],
    then all u_rail[i]."""
    return tuple(name for base in TRACK_OUTPUTS for name in per_contact(base, n_contacts))


@cache
def displacement_names(n_dofs: int) -> tuple[str, ...]:
    """The vehicle's displacements w[1..n_dofs]."""
    return tuple(f"{DISPLACEMENT}[{i}]" for i in range(1, n_dofs + 1))


@cache
def vehicle_output_names(n_dofs: int, n_contacts: int = 1) -> tuple[str, ...]:
    """The vehicle's outputs: the contact forces, then w[1..n_dofs]."""
    return force_names(n_contacts) + displacement_names(n_dofs)


def base_name(name: str) -> str:
    """The quantity a variable name stands for: "P" for P and P[3]."""
    match = _INDEXED.fullmatch(name)
    return match.group(1) if match else name
