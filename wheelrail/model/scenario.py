"""Scenarios: every model, irregularity, time and coupling setting in one flat table.

A scenario is a TOML file (or a dict) whose keys are the fields of :class:`Scenario`; the
built-ins are TOML files in ``wheelrail/model/scenarios`` (:mod:`wheelrail.model.scenario_files`).
Choice fields hold Enum members (:mod:`wheelrail.model.choices`), which compare equal to
their strings.  Unknown keys and bad values raise a one-line :class:`ScenarioError` naming
the key and what is allowed.
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Mapping, TypeVar

from track_model import receptance
from track_model.irregularity import Corrugation, Irregularity, NoIrregularity, RampedIrregularity, SumIrregularity
from track_model.params import TrackParams, check_speed
from track_model.track import Hold
from track_model.wheel_flat import WheelFlat
from vehicle_model.linear import LinearVehicle, chain_vehicle
from vehicle_model.params import ChainParams, ContactLaw, ContactParams, Gravity, InitialState

from ..choices import parse_choice
from ..cosim.coupling.config import CouplingConfig, CouplingMode, OnNonConvergence, Ordering, UpdateKind
from ..errors import ScenarioError
from .choices import FIELD_CHOICES, Backend, IrregularityKind, TrackModel
from .irregularities import check_flats, check_random, normalise_flats, random_profile, wheel_flats
from .profile_file import read_profile_csv
from .vehicle_file import VehicleSpec, load_vehicle_toml
from .vehicle_fmu import VEHICLE_FMU_KEYS, VehicleFmuMap, check_parameters, check_static_load, parse_map

T = TypeVar("T")

_TP, _CORR, _CHAIN, _CONTACT, _CC = TrackParams(), Corrugation(), ChainParams(), ContactParams(), CouplingConfig()


#: The one table of physics field -> scenario key, where the user writes another name for a field
#: (every other field of these objects is the scenario key of the same name).  It builds the
#: physics objects (:meth:`Scenario._physics`) and names, in a physics error, the key the user wrote.
RENAMED: dict[type, dict[str, str]] = {
    TrackParams: {},
    Corrugation: {},
    ChainParams: {"c": "c_vehicle"},  # the track's damping is `c`
    ContactParams: {"law": "contact"},
    CouplingConfig: {"mode": "coupling"},
}
_NAMED = re.compile(r"`(\w+)(\[\d+\])?`")  # a field in a physics message: `name` or `name[i]`


def _checked(key: str, build: Callable[[], T], renamed: Mapping[str, str] | None = None) -> T:
    """``build()``; a physics ValueError becomes a ScenarioError naming the scenario key: each
    field the message names is renamed by ``renamed`` (a row of :data:`RENAMED`), and the key is
    the first one if it is a scenario key, else ``key``."""
    try:
        return build()
    except ScenarioError:
        raise
    except ValueError as exc:
        names = renamed or {}
        text = _NAMED.sub(lambda m: f"`{names.get(m.group(1), m.group(1))}{m.group(2) or ''}`", str(exc))
        match = _NAMED.match(text)
        if match and match.group(1) in FIELD_NAMES:
            raise ScenarioError(f"scenario key {text}", key=match.group(1)) from None
        raise ScenarioError(f"scenario key `{key}`: {text}", key=key) from None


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
    track_model: TrackModel = TrackModel.QUASI_STATIC
    track_hold: Hold = Hold.LINEAR  # how the rail response takes P over a step (TrackSetup.hold)
    # dynamic track, several contacts: error bound of the wheel-to-wheel couplings relative to
    # alpha(0; v); a coupling smaller than it everywhere is dropped (track_model.multi_contact)
    coupling_tol: float = 1e-4
    # irregularity (Eq. 18: the Corrugation defaults)
    irregularity: IrregularityKind = IrregularityKind.NONE
    e: float = _CORR.e
    x_z1: float = _CORR.x_z1
    x_z2: float = _CORR.x_z2
    wavelength: float = _CORR.wavelength
    profile_file: str = ""
    # random irregularity (track_model.spectra, track_model.random_irregularity): a realisation of
    # a standard track spectrum from `seed`, summed with the irregularity above; "psd" for it alone
    psd: str = ""  # "" (none) | "fra-1" .. "fra-6" | "ore-low" | "ore-high"
    seed: int = 0
    lambda_min: float = 1.0  # [m] shortest wavelength of the realisation
    lambda_max: float = 120.0  # [m] longest
    psd_ramp: float = 10.0  # [m] the realisation fades in from x = 0 over this length (0: not)
    # wheel flats (track_model.wheel_flat), one entry per wheel in contact order (fewer: the
    # rest have none); a length of 0 is no flat
    flat_length: tuple[float, ...] = ()  # [m]
    flat_depth: tuple[float, ...] = ()  # [m]; 0 or absent: length^2 / (16 wheel_radius)
    flat_x0: tuple[float, ...] = ()  # [m] wheel position at which the flat first meets the rail
    wheel_radius: float = 0.46  # [m]
    # vehicle (Fig. 2, Table 1: the ChainParams / ContactParams defaults); c_vehicle are
    # the dashpots c1..c_{N-1}
    m: tuple[float, ...] = _CHAIN.m
    k: tuple[float, ...] = _CHAIN.k
    c_vehicle: tuple[float, ...] = _CHAIN.c
    g: float = _CHAIN.g
    contact: ContactLaw = _CONTACT.law
    C_H: float = _CONTACT.C_H
    k_c: float = _CONTACT.k_c
    gravity: Gravity = _CHAIN.gravity
    initial: InitialState = InitialState.REST
    # a general linear vehicle (docs/vehicles.md); when set it replaces m, k, c_vehicle,
    # gravity and g; the contact keys and `initial` still apply; it may have several wheels
    vehicle_file: str = ""
    # a vehicle FMU exported by another tool (wheelrail.model.vehicle_fmu, docs/vehicles.md): when set
    # it replaces every vehicle key above (reported as ignored); [vehicle_fmu_map] names its variables,
    # [vehicle_fmu_parameters] sets start values, vehicle_fmu_P0 [N] > 0 is the static load per wheel
    # (0: the FMU's contact force after initialisation on a rigid rail)
    vehicle_fmu: str = ""
    # (dicts are left out of the hash, not of equality: scenarios stay usable as dict keys)
    vehicle_fmu_map: dict = field(default_factory=dict, hash=False)
    vehicle_fmu_parameters: dict = field(default_factory=dict, hash=False)
    vehicle_fmu_P0: float = 0.0
    # fixed track positions [m] where the rail deflection and bending moment are recorded
    x_obs: tuple[float, ...] = ()
    # time
    step: float = 8e-5  # [s]: 0.6 s in 7500 steps; meets 1e-3 on all six built-ins (docs/accuracy.md)
    tend: float = 0.6
    # coupling (the CouplingConfig defaults)
    coupling: CouplingMode = _CC.mode
    ordering: Ordering = _CC.ordering
    update: UpdateKind = _CC.update
    rtol: float = _CC.rtol
    atol_P: float = _CC.atol_P
    atol_u: float = _CC.atol_u
    max_iterations: int = _CC.max_iterations
    omega: float = _CC.omega
    reuse: int = _CC.reuse
    extrapolation: int = _CC.extrapolation
    on_nonconvergence: OnNonConvergence = _CC.on_nonconvergence
    bracket: bool = _CC.bracket
    backend: Backend = Backend.FMU

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _typed(f.name, f.type, getattr(self, f.name)))
        if self.irregularity == IrregularityKind.PROFILE and not self.profile_file:
            raise ScenarioError('scenario key `profile_file` must name a CSV file when irregularity = "profile"',
                                key="profile_file")
        # physics validation (ScenarioError naming the key): each physics object is built once,
        # here, and cached; the run path below takes them as they are
        params = self.track_params()
        _checked("v", lambda: check_speed(params, self.v))
        if self.track_model == TrackModel.DYNAMIC and not self.c > 0:
            raise ScenarioError(
                f'scenario key `c` must be > 0 N.s/m^2 for track_model = "dynamic" (an undamped track '
                f"radiates: its moving Green's function has no stable realisation), got {self.c!r}", key="c")
        if not (isinstance(self.coupling_tol, float) and 0.0 < self.coupling_tol < 0.1):
            raise ScenarioError(f"scenario key `coupling_tol` must be in (0, 0.1) (relative to alpha(0; v)), "
                                f"got {self.coupling_tol!r}", key="coupling_tol")
        self.chain_params()
        if self.vehicle_file:
            self.vehicle_spec()
        self._check_vehicle_fmu()
        if any(not math.isfinite(x) for x in self.x_obs):
            raise ScenarioError(f"scenario key `x_obs` must hold finite track positions in m, got {list(self.x_obs)}",
                                key="x_obs")
        if not self.vehicle_fmu and not self.P0 > 0:
            raise ScenarioError(f"the vehicle's total static load P0 must be > 0 N, got {self.P0!r}",
                                key="vehicle_file" if self.vehicle_file else "m")
        self.contact_params()
        self.coupling_config()
        self._corrugation  # noqa: B018 -- checked even when unused
        if self.irregularity == IrregularityKind.PROFILE:
            self.irregularity_model()
        for key in ("step", "tend"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ScenarioError(f"scenario key `{key}` must be > 0 s, got {value!r}", key=key)
        check_random(self.psd, self.irregularity, self.seed, self.lambda_min, self.lambda_max, self.v, self.step,
                     self.psd_ramp)
        check_flats(self.flat_length, self.flat_depth, self.flat_x0, self.wheel_radius, self.n_contacts, self.v,
                    self.step)
        for key, value in zip(("flat_length", "flat_depth", "flat_x0"),
                              normalise_flats(self.flat_length, self.flat_depth, self.flat_x0)):
            object.__setattr__(self, key, value)

    def _check_vehicle_fmu(self) -> None:
        if not self.vehicle_fmu:
            for key in VEHICLE_FMU_KEYS[1:]:
                if getattr(self, key):
                    raise ScenarioError(f"scenario key `{key}` is set but `vehicle_fmu` is not", key=key)
            return
        if not self.vehicle_fmu.endswith(".fmu") or not Path(self.vehicle_fmu).is_file():
            raise ScenarioError(f"scenario key `vehicle_fmu` must name an existing .fmu file, got {self.vehicle_fmu!r}",
                                key="vehicle_fmu")
        self.vehicle_fmu_spec()
        check_parameters(self.vehicle_fmu_parameters)
        check_static_load(self.vehicle_fmu_P0)

    @cached_property
    def _vehicle_fmu_spec(self) -> VehicleFmuMap | None:
        return parse_map(self.vehicle_fmu_map) if self.vehicle_fmu else None

    def vehicle_fmu_spec(self) -> VehicleFmuMap | None:
        """The parsed ``[vehicle_fmu_map]`` of a vehicle FMU, or None for wheelrail's own vehicle."""
        return self._vehicle_fmu_spec

    # -- physics objects: each built (and validated) once per scenario, then trusted ------------
    def _physics(self, kind: type[T], key: str) -> T:
        """A ``kind`` of :data:`RENAMED` from the scenario's keys (a ScenarioError naming the key)."""
        renamed = RENAMED[kind]
        return _checked(key, lambda: kind(**{f.name: getattr(self, renamed.get(f.name, f.name))
                                             for f in fields(kind)}), renamed)

    @cached_property
    def _track_params(self) -> TrackParams:
        return self._physics(TrackParams, "E")

    def track_params(self) -> TrackParams:
        return self._track_params

    @cached_property
    def _chain_params(self) -> ChainParams:
        return self._physics(ChainParams, "m")

    def chain_params(self) -> ChainParams:
        return self._chain_params

    @cached_property
    def _vehicle_spec(self) -> VehicleSpec | None:
        return load_vehicle_toml(self.vehicle_file) if self.vehicle_file else None

    def vehicle_spec(self) -> VehicleSpec | None:
        """The vehicle file's contents, or None for the chain of m, k, c_vehicle."""
        return self._vehicle_spec

    @cached_property
    def _vehicle(self) -> LinearVehicle:
        spec = self.vehicle_spec()
        return chain_vehicle(self.chain_params()) if spec is None else spec.linear_vehicle()

    def vehicle(self) -> LinearVehicle:
        """The linear vehicle (the chain of m, k, c_vehicle, or the vehicle file's), built once."""
        return self._vehicle

    @cached_property
    def _contact_params(self) -> ContactParams:
        return self._physics(ContactParams, "contact")

    def contact_params(self) -> ContactParams:
        return self._contact_params

    @cached_property
    def _corrugation(self) -> Corrugation:
        return self._physics(Corrugation, "e")

    @cached_property
    def _irregularity(self) -> Irregularity:
        if self.irregularity == IrregularityKind.CORRUGATION:
            base: Irregularity = self._corrugation
        elif self.irregularity == IrregularityKind.PROFILE:
            base = read_profile_csv(self.profile_file)
        else:
            base = NoIrregularity()
        if not self.psd:
            return base
        random: Irregularity = random_profile(self.psd, self.seed, self.lambda_min, self.lambda_max)
        if self.psd_ramp > 0:
            random = RampedIrregularity(random, self.psd_ramp)
        return random if self.irregularity == IrregularityKind.PSD else SumIrregularity((base, random))

    def wheel_flats(self) -> tuple[WheelFlat | None, ...]:
        """The flat of each wheel in contact order (None: no flat); () without flats."""
        return wheel_flats(self.flat_length, self.flat_depth, self.flat_x0, self.wheel_radius)

    def irregularity_model(self) -> Irregularity:
        return self._irregularity

    @cached_property
    def _coupling_config(self) -> CouplingConfig:
        return self._physics(CouplingConfig, "coupling")

    def coupling_config(self) -> CouplingConfig:
        return self._coupling_config

    def body_dof(self) -> int:
        """0-based index of the car body, where WheelRail.fmu's F_ext acts: the top mass
        of the chain (mass N), or the vehicle file's `body`."""
        if self.vehicle_fmu:
            raise ScenarioError("WheelRail.fmu couples wheelrail's own vehicles, not a `vehicle_fmu` "
                                "(export the scenario as SSP instead)", key="vehicle_fmu")
        spec = self.vehicle_spec()
        return len(self.m) - 1 if spec is None else spec.body

    @property
    def n_masses(self) -> int:
        """Number of vehicle degrees of freedom (outputs w[1..n]; a vehicle FMU's mapped outputs)."""
        if self.vehicle_fmu:
            return len(self.vehicle_fmu_spec().outputs)
        spec = self.vehicle_spec()
        return len(self.m) if spec is None else spec.n

    @property
    def n_contacts(self) -> int:
        """Number of wheels in contact with the rail."""
        if self.vehicle_fmu:
            return self.vehicle_fmu_spec().n_contacts
        spec = self.vehicle_spec()
        return 1 if spec is None else spec.n_contacts

    @property
    def trailing(self) -> tuple[float, ...]:
        """a_i [m]: how far wheel i trails the leading wheel (the vehicle's contact positions)."""
        if self.vehicle_fmu:
            return self.vehicle_fmu_spec().positions
        spec = self.vehicle_spec()
        return (0.0,) if spec is None else spec.positions

    @cached_property
    def P0(self) -> float:
        """Static load per wheel [N]: (m1 + ... + mN) g for the chain, the vehicle's total
        static load over its number of wheels for a vehicle file (each wheel's share for a
        symmetric vehicle).  A vehicle FMU's is `vehicle_fmu_P0`, NaN until a run measures it
        (:func:`wheelrail.host.foreign_vehicle.with_static_load`)."""
        if self.vehicle_fmu:
            return self.vehicle_fmu_P0 if self.vehicle_fmu_P0 > 0 else math.nan
        return self.vehicle().total_load / self.n_contacts

    @cached_property
    def alpha0(self) -> float:
        """alpha(0; v) [m/N] (Eq. 5-6): the steady receptance at the scenario's speed, computed once
        (the quasi-static track's response and the normalisation share it)."""
        return receptance.alpha0(self.track_params(), self.v)

    @cached_property
    def w_static(self) -> float:
        """The paper's normalisation P0 * I(v)/2pi = P0 alpha(0; v) [m]: the single-wheel
        static deflection under the static load per wheel."""
        return self.P0 * self.alpha0

    # -- conversion --------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain data (str, numbers, lists, tables): what a TOML or JSON file holds.  The vehicle
        FMU keys are left out when no vehicle FMU is set (the dicts of other scenarios stay as
        they were)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in VEHICLE_FMU_KEYS and not self.vehicle_fmu:
                continue
            out[f.name] = value.value if f.name in FIELD_CHOICES else list(value) if isinstance(value, tuple) else (
                copy.deepcopy(value) if isinstance(value, dict) else value)
        return out

    def replace(self, **changes: Any) -> "Scenario":
        return build({**self.to_dict(), **changes})


def _typed(key: str, kind: str, val: Any) -> Any:
    """``val`` checked (and normalised) for a field of type ``kind``; ScenarioError otherwise."""
    if key in FIELD_CHOICES:
        try:
            return parse_choice(FIELD_CHOICES[key], key, val, what="scenario key")
        except ValueError as exc:
            raise ScenarioError(str(exc), key=key) from None
    number = isinstance(val, (int, float)) and not isinstance(val, bool)
    if kind == "float":
        if not number:
            raise ScenarioError(f"scenario key `{key}` must be a number, got {val!r}", key=key)
        return float(val)
    if kind == "int":
        if not isinstance(val, int) or isinstance(val, bool):
            raise ScenarioError(f"scenario key `{key}` must be an integer, got {val!r}", key=key)
    elif kind == "bool":
        if not isinstance(val, bool):
            raise ScenarioError(f"scenario key `{key}` must be true or false, got {val!r}", key=key)
    elif kind == "dict":
        if not isinstance(val, Mapping):
            raise ScenarioError(f"scenario key `{key}` must be a table, got {val!r}", key=key)
        return copy.deepcopy(dict(val))
    elif kind == "str":
        if not isinstance(val, str):
            raise ScenarioError(f"scenario key `{key}` must be a string, got {val!r}", key=key)
    elif kind == "tuple[float, ...]":
        if number:
            val = (val,)
        if isinstance(val, (str, bytes)) or not hasattr(val, "__iter__") or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) for x in val
        ):
            raise ScenarioError(f"scenario key `{key}` must be a list of numbers, got {val!r}", key=key)
        return tuple(float(x) for x in val)
    return val


FIELD_NAMES = tuple(f.name for f in fields(Scenario))
#: Scenario key -> its declared type ("float", "int", "bool", "str", "tuple[float, ...]" or an Enum name).
FIELD_TYPES: dict[str, str] = {f.name: str(f.type) for f in fields(Scenario)}


def build(data: Mapping[str, Any]) -> Scenario:
    """A scenario from a flat mapping of its keys (unknown keys refused, naming them).  A
    ``scenario = NAME`` parent is resolved by :func:`wheelrail.model.scenario_files.from_dict`."""
    for key in data:
        if key not in FIELD_NAMES:
            raise ScenarioError(f"unknown scenario key `{key}`; allowed keys: {', '.join(FIELD_NAMES)}", key=key)
    return Scenario(**data)
