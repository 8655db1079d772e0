"""Scenarios: every model, irregularity, time and coupling setting in one flat table.

A scenario is a TOML file (or a dict) whose keys are the fields of :class:`Scenario`; a
built-in is a TOML file in ``wheelrail/scenarios``.  Unknown keys and bad values raise
``ValueError`` with a one-line message naming the key and what is allowed.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

from track_model.irregularity import Corrugation, Irregularity, NoIrregularity, read_profile_csv
from track_model.params import TrackParams, check_speed
from track_model.receptance import alpha0
from vehicle_model.linear import LinearVehicle, chain_vehicle
from vehicle_model.params import ChainParams, ContactParams

from .coupling.config import CouplingConfig
from .vehicle_file import VehicleSpec, load_vehicle_toml

SCENARIO_DIR = Path(__file__).parent / "scenarios"

CHOICES: dict[str, tuple[str, ...]] = {
    "track_model": ("quasi-static", "dynamic"),
    "track_hold": ("linear", "end"),
    "irregularity": ("none", "corrugation", "profile"),
    "contact": ("permanent", "linear", "hertz"),
    "gravity": ("wheel", "each"),
    "initial": ("rest", "static"),
    "coupling": ("iterate", "loop-solve"),
    "ordering": ("gauss-seidel", "jacobi"),
    "update": ("fixed-point", "relaxation", "aitken", "iqn-ils"),
    "on_nonconvergence": ("error", "warn"),
    "backend": ("fmu", "direct"),
}


_TP, _CORR, _CHAIN, _CONTACT, _CC = TrackParams(), Corrugation(), ChainParams(), ContactParams(), CouplingConfig()


@dataclass(frozen=True)
class Scenario:
    """A complete run description (SI units).  Defaults: Table 1, v = 100 m/s, N = 3,
    Hertz contact, the paper's gravity (P0 at the wheel), start from rest, 0.6 s."""

    name: str = "custom"
    description: str = ""
    # track (Eq. 1, Table 1: the TrackParams defaults)
    E: float = _TP.E
    I: float = _TP.I
    rho: float = _TP.rho
    K0: float = _TP.K0
    c: float = _TP.c
    G_P: float = _TP.G_P
    H_P: float = _TP.H_P
    v: float = 100.0
    track_model: str = "quasi-static"
    track_hold: str = "linear"  # how the rail response takes P over a step (TrackSetup.hold)
    # irregularity (Eq. 18: the Corrugation defaults)
    irregularity: str = "none"
    e: float = _CORR.e
    x_z1: float = _CORR.x_z1
    x_z2: float = _CORR.x_z2
    wavelength: float = _CORR.wavelength
    profile_file: str = ""
    # vehicle (Fig. 2, Table 1: the ChainParams / ContactParams defaults); c_vehicle are
    # the dashpots c1..c_{N-1}
    m: tuple[float, ...] = _CHAIN.m
    k: tuple[float, ...] = _CHAIN.k
    c_vehicle: tuple[float, ...] = _CHAIN.c
    g: float = _CHAIN.g
    contact: str = _CONTACT.law.value
    C_H: float = _CONTACT.C_H
    k_c: float = _CONTACT.k_c
    gravity: str = _CHAIN.gravity.value
    initial: str = "rest"
    # a general linear vehicle (docs/vehicles.md); when set it replaces m, k, c_vehicle,
    # gravity and g; the contact keys and `initial` still apply
    vehicle_file: str = ""
    # time
    step: float = 8e-5  # [s]: 0.6 s in 7500 steps; meets 1e-3 on all six built-ins (docs/accuracy.md)
    tend: float = 0.6
    # coupling (the CouplingConfig defaults)
    coupling: str = _CC.mode.value
    ordering: str = _CC.ordering.value
    update: str = _CC.update.value
    rtol: float = _CC.rtol
    atol_P: float = _CC.atol_P
    atol_u: float = _CC.atol_u
    max_iterations: int = _CC.max_iterations
    omega: float = _CC.omega
    reuse: int = _CC.reuse
    extrapolation: int = _CC.extrapolation
    on_nonconvergence: str = _CC.on_nonconvergence.value
    bracket: bool = _CC.bracket
    backend: str = "fmu"

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name in CHOICES and val not in CHOICES[f.name]:
                allowed = " | ".join(f'"{c}"' for c in CHOICES[f.name])
                raise ValueError(f"scenario key `{f.name}` must be one of {allowed}, got {val!r}")
            if f.type == "float":
                if isinstance(val, bool) or not isinstance(val, (int, float)):
                    raise ValueError(f"scenario key `{f.name}` must be a number, got {val!r}")
                object.__setattr__(self, f.name, float(val))
            elif f.type == "int":
                if isinstance(val, bool) or not isinstance(val, int):
                    raise ValueError(f"scenario key `{f.name}` must be an integer, got {val!r}")
            elif f.type == "bool":
                if not isinstance(val, bool):
                    raise ValueError(f"scenario key `{f.name}` must be true or false, got {val!r}")
            elif f.type == "str":
                if not isinstance(val, str):
                    raise ValueError(f"scenario key `{f.name}` must be a string, got {val!r}")
            elif f.type == "tuple[float, ...]":
                if isinstance(val, (int, float)) and not isinstance(val, bool):
                    val = (val,)
                if isinstance(val, (str, bytes)) or not hasattr(val, "__iter__"):
                    raise ValueError(f"scenario key `{f.name}` must be a list of numbers, got {val!r}")
                if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in val):
                    raise ValueError(f"scenario key `{f.name}` must be a list of numbers, got {val!r}")
                object.__setattr__(self, f.name, tuple(float(x) for x in val))
        if self.irregularity == "profile" and not self.profile_file:
            raise ValueError('scenario key `profile_file` must name a CSV file when irregularity = "profile"')
        # physics validation (raises ValueError naming the parameter)
        self.track_params()
        check_speed(self.track_params(), self.v)
        self.chain_params()
        if self.vehicle_file:
            self.vehicle_spec()
        self.contact_params()
        self.coupling_config()
        Corrugation(self.e, self.x_z1, self.x_z2, self.wavelength)  # validated even when unused
        if self.irregularity == "profile":
            self.irregularity_model()
        if not (math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"scenario key `step` must be > 0 s, got {self.step!r}")
        if not (math.isfinite(self.tend) and self.tend > 0):
            raise ValueError(f"scenario key `tend` must be > 0 s, got {self.tend!r}")

    # -- physics objects -------------------------------------------------------------
    def track_params(self) -> TrackParams:
        return TrackParams(self.E, self.I, self.rho, self.K0, self.c, self.G_P, self.H_P)

    def chain_params(self) -> ChainParams:
        return ChainParams(self.m, self.k, self.c_vehicle, self.g, self.gravity)

    def vehicle_spec(self) -> VehicleSpec | None:
        """The vehicle file's contents, or None for the chain of m, k, c_vehicle."""
        return load_vehicle_toml(self.vehicle_file) if self.vehicle_file else None

    def vehicle(self) -> LinearVehicle:
        spec = self.vehicle_spec()
        return chain_vehicle(self.chain_params()) if spec is None else spec.linear_vehicle()

    def contact_params(self) -> ContactParams:
        return ContactParams(self.contact, self.C_H, self.k_c)

    def irregularity_model(self) -> Irregularity:
        if self.irregularity == "corrugation":
            return Corrugation(self.e, self.x_z1, self.x_z2, self.wavelength)
        if self.irregularity == "profile":
            return read_profile_csv(self.profile_file)
        return NoIrregularity()

    def coupling_config(self) -> CouplingConfig:
        return CouplingConfig(
            mode=self.coupling,
            ordering=self.ordering,
            update=self.update,
            rtol=self.rtol,
            atol_P=self.atol_P,
            atol_u=self.atol_u,
            max_iterations=self.max_iterations,
            omega=self.omega,
            reuse=self.reuse,
            extrapolation=self.extrapolation,
            on_nonconvergence=self.on_nonconvergence,
            bracket=self.bracket,
        )

    def body_dof(self) -> int:
        """0-based index of the car body, where WheelRail.fmu's F_ext acts: the top mass
        of the chain (mass N), or the vehicle file's `body`."""
        spec = self.vehicle_spec()
        return len(self.m) - 1 if spec is None else spec.body

    @property
    def n_masses(self) -> int:
        """Number of vehicle degrees of freedom (outputs w[1..n])."""
        spec = self.vehicle_spec()
        return len(self.m) if spec is None else spec.n

    @property
    def P0(self) -> float:
        """Static load (m1 + ... + mN) g [N]."""
        return self.vehicle().total_load

    @property
    def w_static(self) -> float:
        """The paper's normalisation P0 * I(v)/2pi = P0 alpha(0; v) [m]."""
        return self.P0 * alpha0(self.track_params(), self.v)

    # -- conversion --------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def replace(self, **changes: Any) -> "Scenario":
        return from_dict({**self.to_dict(), **changes})


_FIELD_NAMES = tuple(f.name for f in fields(Scenario))


def from_dict(data: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> Scenario:
    """Build a scenario from a flat mapping; ``base`` ("scenario = NAME" or a dict) first."""
    data = dict(data)
    merged: dict[str, Any] = {}
    parent = data.pop("scenario", None)
    if parent is not None:
        merged.update(builtin(str(parent)).to_dict())
    if base:
        merged.update(base)
    for key in data:
        if key not in _FIELD_NAMES:
            raise ValueError(
                f"unknown scenario key `{key}`; allowed keys: {', '.join(_FIELD_NAMES)}"
            )
    merged.update(data)
    return Scenario(**merged)


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table of a TOML file; a one-line ValueError naming the ``what`` file otherwise."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{what} file {str(path)!r} does not exist")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} file {p.name}: invalid TOML: {exc}") from None


def load_toml(path: str | Path) -> Scenario:
    """Read a scenario TOML file (flat keys; ``scenario = "NAME"`` starts from a built-in)."""
    p = Path(path)
    data = read_toml(p, "scenario")
    data.setdefault("name", p.stem)
    vehicle = data.get("vehicle_file")
    if isinstance(vehicle, str) and vehicle and (p.parent / vehicle).is_file():
        data["vehicle_file"] = str((p.parent / vehicle).resolve())  # relative to the scenario file
    return from_dict(data)


def builtin_names() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def builtin(name: str) -> Scenario:
    """A built-in scenario by name."""
    path = SCENARIO_DIR / f"{name}.toml"
    if not path.is_file():
        raise ValueError(f"unknown scenario {name!r}; built-ins: {', '.join(builtin_names())}")
    return load_toml(path)


def resolve(spec: str) -> Scenario:
    """A built-in name, a path to a TOML file or an SSP archive (.ssp, see wheelrail.ssp)."""
    if spec in builtin_names():
        return builtin(spec)
    if spec.endswith(".ssp"):
        from .ssp import load_ssp

        return load_ssp(spec)
    if spec.endswith(".toml") or Path(spec).exists():
        return load_toml(spec)
    raise ValueError(f"unknown scenario {spec!r}; built-ins: {', '.join(builtin_names())}, or a .toml file")
