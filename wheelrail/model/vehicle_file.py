"""Vehicle files: a general linear vehicle  M x'' + C x' + K x = G - e_w P  in TOML.

A vehicle file replaces the paper's chain (scenario keys m, k, c_vehicle, gravity, g) by
any linear vehicle with one or several wheel degrees of freedom in contact
(docs/vehicles.md)::

    name = "resilient-wheel"
    description = "car body - bogie - axle - resilient wheel tyre"
    dofs = ["body", "bogie", "axle", "tyre"]       # matrix order; output w[i] is dofs[i-1]
    dof_descriptions = ["...", "...", "...", "..."] # optional
    wheel = "tyre"            # the DOF in contact: its name, or its 1-BASED index (here 4)
    # wheels = ["front", "rear"]   # ... or several wheels in contact, the leading one first,
    # positions = [0.0, 2.5]       #   and how far each trails the first [m] (0, then increasing)
    # rotations = ["frame_pitch"]  # optional: DOFs that are rotations [rad] (no weight of their own)
    body = "body"             # optional: the DOF WheelRail.fmu's F_ext loads (default: the first)
    M = [[...], ...]          # kg, symmetric positive definite (a flat list: diagonal)
    K = [[...], ...]          # N/m, symmetric positive semi-definite
    C = [[...], ...]          # N.s/m, symmetric positive semi-definite
    gravity = "each"          # static loads: "each" (G = g M 1) | "wheel" (all at the wheel),
    g = 9.81                  #   with g [m/s2] (default 9.81) ...
    # G = [...]               # ... or explicit static loads [N], positive down (not both)
    initial = "rest"          # optional default of the FMU's `initial`
    [contact]                 # optional defaults of the FMU's contact parameters
    law = "hertz"             # "permanent" | "linear" | "hertz"
    C_H = 98.92e9             # N/m1.5
    k_c = 1.5e9               # N/m

Degrees of freedom are vertical displacements [m], positive down.  Index conventions:
``wheel`` in the file is 1-based, like the outputs w[1..n]; :attr:`VehicleSpec.wheel` is
0-based, like :class:`vehicle_model.linear.LinearVehicle`.  Errors are one-line
``ValueError`` messages naming the file and the key.  This module parses the file's table;
opening it (a path, or the bare name of a shipped vehicle) is the I/O layer's
(:func:`wheelrail.io.scenario_files.load_vehicle_toml`).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from vehicle_model.linear import LinearVehicle, gravity_loads
from vehicle_model.params import ContactParams, Gravity, InitialState, check_number

from ..choices import parse_choice
from ..errors import ScenarioError

#: Shipped vehicle files, found by bare file name when no such file exists.
VEHICLES_DIR = Path(__file__).parent / "vehicles"

#: Keys a vehicle file may hold (``contact`` is a table).
KEYS = ("format", "name", "description", "dofs", "dof_descriptions", "wheel", "wheels", "positions", "body",
        "rotations", "M", "K", "C", "G", "gravity", "g", "initial", "contact")
CONTACT_KEYS = ("law", "C_H", "k_c")
#: The only format version so far.
FORMAT = 1

Matrix = tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class VehicleSpec:
    """A linear vehicle read from a file (SI units).

    dofs / dof_descriptions  names and descriptions of the n degrees of freedom
    M, C, K  mass [kg], damping [N.s/m] and stiffness [N/m] matrices (n x n)
    wheel    index of the (first) wheel DOF in contact, 0-BASED (the file's is 1-based)
    wheels   indices of every wheel DOF in contact, 0-BASED, leading wheel first (default: (wheel,))
    positions  a_i [m]: how far wheel i trails the first (0 for the first, increasing)
    rotations  indices of DOFs that are rotations [rad], 0-BASED: they carry no weight
    body     index of the car body DOF, 0-BASED: where an external load F_ext acts
    G        explicit static loads [N], positive down, or None to use ``gravity``
    gravity  Gravity convention for G from g (None with explicit G)
    g        gravitational acceleration [m/s2] (used only with ``gravity``)
    contact, initial  defaults for the Vehicle FMU's parameters
    """

    name: str
    description: str
    dofs: tuple[str, ...]
    dof_descriptions: tuple[str, ...]
    M: Matrix
    C: Matrix
    K: Matrix
    wheel: int
    body: int = 0
    G: tuple[float, ...] | None = None
    gravity: Gravity | None = Gravity.EACH
    g: float = 9.81
    contact: ContactParams = field(default_factory=ContactParams)
    initial: InitialState = InitialState.REST
    wheels: tuple[int, ...] = ()
    positions: tuple[float, ...] = ()
    rotations: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if set(self.rotations) & set(self.wheels or (self.wheel,)):
            raise ValueError("a wheel in contact must be a vertical displacement, not one of `rotations`")
        wheels = tuple(self.wheels) or (self.wheel,)
        object.__setattr__(self, "wheels", wheels)
        object.__setattr__(self, "wheel", wheels[0])
        positions = tuple(float(a) for a in self.positions) or (0.0,) * (len(wheels) == 1)
        if len(positions) != len(wheels):
            raise ValueError(f"`positions` must hold {len(wheels)} distances in m (one per wheel), "
                             f"got {list(positions)}")
        if positions[0] != 0.0 or any(not math.isfinite(a) for a in positions) or any(
            b <= a for a, b in zip(positions, positions[1:])
        ):
            raise ValueError(f"`positions` must start at 0 m (the leading wheel) and increase, got {list(positions)}")
        object.__setattr__(self, "positions", positions)
        if (self.G is None) == (self.gravity is None):
            raise ValueError("give exactly one of `G` (static loads in N) and `gravity` (with `g`)")
        if self.gravity is not None:
            object.__setattr__(self, "gravity", parse_choice(Gravity, "gravity", self.gravity))
        object.__setattr__(self, "g", check_number("g", self.g, "m/s2"))
        object.__setattr__(self, "initial", parse_choice(InitialState, "initial", self.initial))
        n = len(self.dofs)
        if n < 1 or len(set(self.dofs)) != n or not all(isinstance(d, str) and d for d in self.dofs):
            raise ValueError(f"`dofs` must be distinct non-empty names, got {list(self.dofs)!r}")
        if len(self.dof_descriptions) != n:
            raise ValueError(f"`dof_descriptions` must hold {n} strings (one per DOF), "
                             f"got {len(self.dof_descriptions)}")
        if not 0 <= self.body < n:
            raise ValueError(f"`body` must be a DOF index in 0..{n - 1} (0-based), got {self.body!r}")
        vehicle = self.linear_vehicle()  # validates M, C, K, G and wheel
        if vehicle.n != n:
            raise ValueError(f"`M` is {vehicle.n}x{vehicle.n} but `dofs` names {n} degrees of freedom")
        if not vehicle.total_load > 0:
            raise ValueError(
                f"the static loads must sum to > 0 N (the static wheel load P0), got {vehicle.total_load:g} N"
            )

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return len(self.dofs)

    @property
    def n_contacts(self) -> int:
        """Number of wheels in contact."""
        return len(self.wheels)

    def static_loads(self) -> np.ndarray:
        """G [N], positive down: explicit, or from ``gravity`` and ``g``."""
        if self.G is not None:
            return np.array(self.G, dtype=float)
        return gravity_loads(np.array(self.M), self.g, self.gravity, self.wheel, np.array(self.K), self.wheels,
                             self.rotations)

    def linear_vehicle(self) -> LinearVehicle:
        """The vehicle for :mod:`vehicle_model` (the FMU builds the same from :meth:`to_config`)."""
        return LinearVehicle(np.array(self.M), np.array(self.C), np.array(self.K), self.static_loads(), self.wheel,
                             self.wheels)

    def digest(self) -> str:
        """Short hash of the vehicle's contents (:meth:`to_config`): what an FMU was built for."""
        return hashlib.sha256(json.dumps(self.to_config(), sort_keys=True).encode()).hexdigest()[:16]

    def to_config(self) -> dict[str, Any]:
        """Plain JSON data for the Vehicle FMU's resources (fmu_src.variables.LINEAR_CONFIG)."""
        return {
            "name": self.name, "description": self.description,
            "dofs": list(self.dofs), "dof_descriptions": list(self.dof_descriptions),
            "M": [list(r) for r in self.M], "C": [list(r) for r in self.C], "K": [list(r) for r in self.K],
            "wheel": self.wheel, "body": self.body, "G": None if self.G is None else list(self.G),
            "gravity": None if self.gravity is None else self.gravity.value, "g": self.g,
            "contact": {"law": self.contact.law.value, "C_H": self.contact.C_H, "k_c": self.contact.k_c},
            "initial": self.initial.value,
            **({"wheels": list(self.wheels), "positions": list(self.positions)} if self.n_contacts > 1 else {}),
            **({"rotations": list(self.rotations)} if self.rotations else {}),
        }


def spec_from_config(config: Mapping[str, Any]) -> VehicleSpec:
    """The inverse of :meth:`VehicleSpec.to_config` (what a Vehicle FMU carries)."""
    def matrix(rows: Any) -> Matrix:
        return tuple(tuple(float(x) for x in row) for row in rows)

    contact = config["contact"]
    return VehicleSpec(
        name=config["name"], description=config["description"],
        dofs=tuple(config["dofs"]), dof_descriptions=tuple(config["dof_descriptions"]),
        M=matrix(config["M"]), C=matrix(config["C"]), K=matrix(config["K"]),
        wheel=int(config["wheel"]), body=int(config["body"]),
        G=None if config["G"] is None else tuple(float(x) for x in config["G"]),
        gravity=config["gravity"], g=float(config["g"]),
        contact=ContactParams(contact["law"], contact["C_H"], contact["k_c"]),
        initial=config["initial"],
        wheels=tuple(int(w) for w in config.get("wheels", ())),
        positions=tuple(float(a) for a in config.get("positions", ())),
        rotations=tuple(int(r) for r in config.get("rotations", ())),
    )


def spec_from_file(data: Mapping[str, Any], path: str | Path) -> VehicleSpec:
    """The spec of the vehicle file ``path`` whose table is ``data`` (read by the I/O layer,
    :func:`wheelrail.io.scenario_files.load_vehicle_toml`, or by WheelRail.fmu from its
    resources); ScenarioError "vehicle file NAME: ..." naming the key."""
    p = Path(path)
    try:
        return spec_from_dict(data, default_name=p.stem)
    except ValueError as exc:
        raise ScenarioError(f"vehicle file {p.name}: {exc}", key="vehicle_file") from None


def spec_from_dict(data: Mapping[str, Any], default_name: str = "vehicle") -> VehicleSpec:
    """A :class:`VehicleSpec` from the file's keys (see the module docstring)."""
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise ValueError(f"unknown key `{unknown[0]}`; allowed keys: {', '.join(KEYS)}")
    if data.get("format", FORMAT) != FORMAT:
        raise ValueError(f"`format` must be {FORMAT}, got {data['format']!r}")
    for key in ("dofs", "M", "K", "C"):
        if key not in data:
            raise ValueError(f"missing key `{key}`")
    if ("wheel" in data) == ("wheels" in data):
        raise ValueError("give exactly one of `wheel` (the DOF in contact) and `wheels` (several, with `positions`)")
    if "positions" in data and "wheels" not in data:
        raise ValueError("`positions` needs `wheels`")
    dofs = _strings("dofs", data["dofs"])
    if "wheels" in data:
        if not isinstance(data["wheels"], list) or not data["wheels"]:
            raise ValueError(f"`wheels` must be a list of DOF names or 1-based indices, got {data['wheels']!r}")
        wheels = tuple(_dof_index("wheels", w, dofs) for w in data["wheels"])
    else:
        wheels = (_dof_index("wheel", data["wheel"], dofs),)
    n = len(dofs)
    descriptions = _strings("dof_descriptions", data.get("dof_descriptions", [""] * n))
    M = _matrix("M", data["M"], n, "kg", diagonal_ok=True)
    K, C = _matrix("K", data["K"], n, "N/m"), _matrix("C", data["C"], n, "N.s/m")
    if "G" in data and ("gravity" in data or "g" in data):
        raise ValueError("give either `G` (static loads in N) or `gravity` with `g`, not both")
    G = _vector("G", data["G"], n, "N") if "G" in data else None
    gravity = None if G is not None else data.get("gravity", Gravity.EACH.value)
    contact = data.get("contact", {})
    if not isinstance(contact, Mapping):
        raise ValueError(f"`contact` must be a table with keys {', '.join(CONTACT_KEYS)}, got {contact!r}")
    bad = [k for k in contact if k not in CONTACT_KEYS]
    if bad:
        raise ValueError(f"unknown key `contact.{bad[0]}`; allowed: {', '.join(CONTACT_KEYS)}")
    defaults = ContactParams()
    try:
        contact_params = ContactParams(
            law=contact.get("law", defaults.law),
            C_H=contact.get("C_H", defaults.C_H),
            k_c=contact.get("k_c", defaults.k_c),
        )
    except ValueError as exc:
        raise ValueError(f"`contact` table: {exc}") from None
    return VehicleSpec(
        name=_string("name", data.get("name", default_name)),
        description=_string("description", data.get("description", "")),
        dofs=dofs,
        dof_descriptions=descriptions,
        M=M, C=C, K=K,
        wheel=wheels[0],
        wheels=wheels,
        positions=_positions(data, len(wheels)),
        rotations=tuple(_dof_index("rotations", r, dofs) for r in _list("rotations", data.get("rotations", []))),
        body=_dof_index("body", data.get("body", 1), dofs),
        G=G,
        gravity=gravity,
        g=data.get("g", 9.81),
        contact=contact_params,
        initial=data.get("initial", InitialState.REST.value),
    )


def _positions(data: Mapping[str, Any], n: int) -> tuple[float, ...]:
    if n == 1 and "positions" not in data:
        return (0.0,)
    if "positions" not in data:
        raise ValueError(f"`positions` must give the {n} wheels' distances behind the first [m], e.g. [0.0, 2.5]")
    return _vector("positions", data["positions"], n, "m")


def _list(key: str, value: object) -> list:
    if not isinstance(value, list):
        raise ValueError(f"`{key}` must be a list of DOF names or 1-based indices, got {value!r}")
    return value


def _string(key: str, value: object) -> str:
    if not isinstance(value, str):
        raise ValueError(f"`{key}` must be a string, got {value!r}")
    return value


def _strings(key: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"`{key}` must be a list of strings, got {value!r}")
    return tuple(value)


def _number(key: str, x: object, unit: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ValueError(f"`{key}` must hold finite numbers in {unit}, got {x!r}")
    return float(x)


def _vector(key: str, value: object, n: int, unit: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise ValueError(f"`{key}` must be a list of {n} numbers in {unit} (one per DOF), got {value!r}")
    return tuple(_number(key, x, unit) for x in value)


def _matrix(key: str, value: object, n: int, unit: str, diagonal_ok: bool = False) -> Matrix:
    if diagonal_ok and isinstance(value, list) and value and not isinstance(value[0], list):
        diag = _vector(key, value, n, unit)
        return tuple(tuple(diag[i] if i == j else 0.0 for j in range(n)) for i in range(n))
    shape = f"{n}x{n}"
    if not isinstance(value, list) or len(value) != n or not all(isinstance(r, list) and len(r) == n for r in value):
        raise ValueError(f"`{key}` must be a {shape} matrix (a list of {n} rows of {n} numbers) in {unit}")
    return tuple(tuple(_number(key, x, unit) for x in row) for row in value)


def _dof_index(key: str, value: object, dofs: tuple[str, ...]) -> int:
    """The 0-based index of a DOF from its name or its 1-based index."""
    n = len(dofs)
    if isinstance(value, str):
        if value not in dofs:
            raise ValueError(f"`{key}` must name one of `dofs` ({', '.join(dofs)}), got {value!r}")
        return dofs.index(value)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= n:
        raise ValueError(f"`{key}` must be a DOF name or a 1-based index in 1..{n}, got {value!r}")
    return value - 1
