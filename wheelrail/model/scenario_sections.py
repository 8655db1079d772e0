"""The sections of a scenario: track, irregularity, vehicle, contact, coupling and run.

Each section is a frozen dataclass of the flat scenario keys it holds (:data:`KEYS
<wheelrail.model.scenario_keys.KEYS>` says which), checked at construction (a one-line
ScenarioError naming the key the user wrote) and trusted from then on.  A section builds its
physics object once (``track.params``, ``vehicle.chain``, ``contact.params``,
``coupling.config``, ``irregularity.model``).  No section opens a file: the vehicle file's
contents (``vehicle.spec``), the profile's samples (``irregularity.profile``) and the track
file's keys (``track.file_values``) are read by the I/O layer
(:func:`wheelrail.io.scenario_files.read_inputs`) and handed in by
:func:`wheelrail.model.scenario.build` (:mod:`wheelrail.model.scenario_inputs`).
Checks that need two sections (the speed against the step, the flats against the wheels, the
static load) are :class:`~wheelrail.model.scenario.Scenario`'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any, ClassVar, TypeVar

from track_model.discrete.params import DiscreteTrackParams, RailKind
from track_model.irregularity import (
    Corrugation, Irregularity, NoIrregularity, ProfileIrregularity, RampedIrregularity, SumIrregularity,
)
from track_model.params import Speed, TrackParams, check_speed
from track_model.track import Hold
from track_model.wheel_flat import WheelFlat
from vehicle_model.linear import LinearVehicle, chain_vehicle
from vehicle_model.params import ChainParams, ContactLaw, ContactParams, Gravity, InitialState

from ..cosim.coupling.config import CouplingConfig, CouplingMode, OnNonConvergence, Ordering, UpdateKind
from ..errors import ScenarioError
from .choices import Backend, FmiVersion, FmuKind, IrregularityKind, TrackModel
from .irregularities import random_profile, wheel_flats
from .scenario_keys import CONTACT, COUPLING, IRREGULARITY, RUN, TRACK, VEHICLE, checked, section_keys, typed
from .vehicle_file import VehicleSpec
from .vehicle_fmu import VEHICLE_FMU_KEYS, VehicleFmuMap, check_parameters, check_static_load, parse_map

T = TypeVar("T")

_TP, _CORR, _CHAIN, _CONTACT, _CC = TrackParams(), Corrugation(), ChainParams(), ContactParams(), CouplingConfig()
_DTP = DiscreteTrackParams()
#: The discrete track's physics field (DiscreteTrackParams) -> its scenario key: prefixed, since the
#: continuous track's E, I and rho (a mass per length there) are other quantities of another rail.
DISCRETE_KEYS: dict[str, str] = {
    "rail": "rail_beam", "E": "rail_E", "G": "rail_G", "kappa": "rail_kappa", "A": "rail_A", "I": "rail_I",
    "rho": "rail_density", "beta_r": "rail_beta", "d": "sleeper_spacing", "k_p": "pad_k", "c_p": "pad_c",
    "m_s": "sleeper_mass", "k_b": "ballast_k", "c_b": "ballast_c",
}
#: Keys of the discrete track only (refused with another track model when set).
DISCRETE_ONLY = ("track_file", *DISCRETE_KEYS.values(), "bay_x0")
#: Keys of the continuous tracks only (refused with the discrete track when set).
CONTINUOUS_ONLY = ("E", "I", "rho", "K0", "c", "G_P", "H_P", "coupling_tol")
#: metadata of a field that holds a file's contents (wheelrail.model.scenario_inputs.Inputs): no scenario key
LOADED = {"loaded": True}


def _loaded() -> Any:
    return field(default=None, compare=False, hash=False, repr=False, metadata=LOADED)


@dataclass(frozen=True)
class _Section:
    """Types every key field (:func:`~wheelrail.model.scenario_keys.typed`), then :meth:`_check`."""

    SECTION: ClassVar[str]

    def __post_init__(self) -> None:
        keys = section_keys(self.SECTION)
        for f in fields(self):
            if not f.metadata.get("loaded"):
                object.__setattr__(self, f.name, typed(keys[f.name], str(f.type), getattr(self, f.name)))
        self._check()

    def _check(self) -> None:
        """The section's own checks (ScenarioError naming the key)."""

    def _physics(self, kind: type[T], key: str) -> T:
        """A ``kind`` from the fields of the same names (a ScenarioError naming the key)."""
        renamed = {name: k for name, k in section_keys(self.SECTION).items() if name != k}
        return checked(key, lambda: kind(**{f.name: getattr(self, f.name) for f in fields(kind)}), renamed)


@dataclass(frozen=True)
class TrackSection(_Section):
    """The rail and its foundation (Eq. 1, Table 1: the TrackParams defaults) and the speed."""

    SECTION: ClassVar[str] = TRACK
    E: float = _TP.E
    I: float = _TP.I  # noqa: E741 -- the paper's symbol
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
    # the discrete track (track_model = "discrete", track_model.discrete; the DiscreteTrackParams
    # defaults are ballasted-uic60): a file of these keys, found in wheelrail/model/tracks by bare name
    track_file: str = ""
    rail_beam: RailKind = _DTP.rail  # "timoshenko" | "euler-bernoulli"
    rail_E: float = _DTP.E  # [Pa]
    rail_G: float = _DTP.G  # [Pa] (Timoshenko)
    rail_kappa: float = _DTP.kappa  # shear coefficient (Timoshenko)
    rail_A: float = _DTP.A  # [m^2]
    rail_I: float = _DTP.I  # [m^4]
    rail_density: float = _DTP.rho  # [kg/m^3] (the continuous track's `rho` is kg/m)
    rail_beta: float = _DTP.beta_r  # [s] Kelvin-Voigt: E(1 + rail_beta d/dt)
    sleeper_spacing: float = _DTP.d  # [m]
    pad_k: float = _DTP.k_p  # [N/m]
    pad_c: float = _DTP.c_p  # [N.s/m]
    sleeper_mass: float = _DTP.m_s  # [kg] a half-sleeper
    ballast_k: float = _DTP.k_b  # [N/m] under a half-sleeper
    ballast_c: float = _DTP.c_b  # [N.s/m]
    bay_x0: float = 0.0  # [m] wheel 1's start past a sleeper: 0 above a sleeper, sleeper_spacing/2 mid-span
    file_values: dict | None = _loaded()  # the keys of `track_file` (to_dict leaves out what it sets)

    def _check(self) -> None:
        discrete = self.track_model == TrackModel.DISCRETE
        defaults = {f.name: f.default for f in fields(self)}
        for key in DISCRETE_ONLY if not discrete else CONTINUOUS_ONLY:
            if getattr(self, key) != defaults[key]:
                what = ('track_model = "discrete" only' if not discrete else
                        'the continuous tracks only, not track_model = "discrete" (its rail: rail_E, rail_I, '
                        'rail_density [kg/m^3], ...)')
                raise ScenarioError(f"scenario key `{key}` applies to {what}; got {getattr(self, key)!r} "
                                    f"with track_model = {self.track_model.value!r}", key=key)
        if discrete:
            self.discrete  # noqa: B018
            if not (math.isfinite(self.v) and self.v >= 0.0):
                raise ScenarioError(f"scenario key `v` must be finite and >= 0 m/s, got {self.v!r}", key="v")
            if not math.isfinite(self.bay_x0):
                raise ScenarioError(f"scenario key `bay_x0` must be a finite position in m past a sleeper, "
                                    f"got {self.bay_x0!r}", key="bay_x0")
            return
        self.speed  # noqa: B018
        if self.track_model == TrackModel.DYNAMIC and not self.c > 0:
            raise ScenarioError(
                f'scenario key `c` must be > 0 N.s/m^2 for track_model = "dynamic" (an undamped track '
                f"radiates: its moving Green's function has no stable realisation), got {self.c!r}", key="c")
        if not (isinstance(self.coupling_tol, float) and 0.0 < self.coupling_tol < 0.1):
            raise ScenarioError(f"scenario key `coupling_tol` must be in (0, 0.1) (relative to alpha(0; v)), "
                                f"got {self.coupling_tol!r}", key="coupling_tol")

    @cached_property
    def params(self) -> TrackParams:
        return self._physics(TrackParams, "E")

    @cached_property
    def speed(self) -> Speed:
        """``v`` validated once, for a continuous track (0 <= v < v_cr): what the physics takes
        (trusted below here, :class:`track_model.params.Speed`)."""
        params = self.params
        return checked("v", lambda: check_speed(params, self.v))

    @cached_property
    def discrete(self) -> DiscreteTrackParams:
        """The discrete track's parameters (DISCRETE_KEYS: its fields' scenario keys)."""
        return checked("rail_E", lambda: DiscreteTrackParams(
            **{name: getattr(self, key) for name, key in DISCRETE_KEYS.items()}), DISCRETE_KEYS)


@dataclass(frozen=True)
class IrregularitySection(_Section):
    """What excites the contact: a corrugation (Eq. 18: the Corrugation defaults) or a measured
    profile, a random realisation of a track spectrum, and wheel flats."""

    SECTION: ClassVar[str] = IRREGULARITY
    kind: IrregularityKind = IrregularityKind.NONE  # key `irregularity`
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
    profile: ProfileIrregularity | None = _loaded()  # the samples of `profile_file` (kind = "profile")

    def _check(self) -> None:
        if self.kind == IrregularityKind.PROFILE:
            if not self.profile_file:
                raise ScenarioError('scenario key `profile_file` must name a CSV file when irregularity = "profile"',
                                    key="profile_file")
            if self.profile is None:
                raise ValueError("IrregularitySection: `profile_file` is not read; build the scenario with "
                                 "wheelrail.io.scenario_files.from_keys")
        self.corrugation  # noqa: B018 -- checked even when unused

    @cached_property
    def corrugation(self) -> Corrugation:
        return self._physics(Corrugation, "e")

    @cached_property
    def model(self) -> Irregularity:
        """The rail irregularity z(x) of the kind, plus the random realisation when `psd` is set."""
        if self.kind == IrregularityKind.CORRUGATION:
            base: Irregularity = self.corrugation
        elif self.kind == IrregularityKind.PROFILE:
            assert self.profile is not None  # _check
            base = self.profile
        else:
            base = NoIrregularity()
        if not self.psd:
            return base
        random: Irregularity = random_profile(self.psd, self.seed, self.lambda_min, self.lambda_max)
        if self.psd_ramp > 0:
            random = RampedIrregularity(random, self.psd_ramp)
        return random if self.kind == IrregularityKind.PSD else SumIrregularity((base, random))

    def wheel_flats(self) -> tuple[WheelFlat | None, ...]:
        """The flat of each wheel in contact order (None: no flat); () without flats."""
        return wheel_flats(self.flat_length, self.flat_depth, self.flat_x0, self.wheel_radius)


@dataclass(frozen=True)
class VehicleSection(_Section):
    """The vehicle: the paper's chain (Fig. 2, Table 1: the ChainParams defaults), a vehicle
    file, or a vehicle FMU exported by another tool."""

    SECTION: ClassVar[str] = VEHICLE
    m: tuple[float, ...] = _CHAIN.m
    k: tuple[float, ...] = _CHAIN.k
    c: tuple[float, ...] = _CHAIN.c  # key `c_vehicle`: the dashpots c1..c_{N-1}
    g: float = _CHAIN.g
    gravity: Gravity = _CHAIN.gravity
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
    spec: VehicleSpec | None = _loaded()  # the contents of `vehicle_file`

    def _check(self) -> None:
        self.chain  # noqa: B018 -- checked even when a vehicle file replaces it
        if self.vehicle_file and self.spec is None:
            raise ValueError("VehicleSection: `vehicle_file` is not read; build the scenario with "
                             "wheelrail.io.scenario_files.from_keys")
        if not self.vehicle_fmu:
            for key in VEHICLE_FMU_KEYS[1:]:
                if getattr(self, key):
                    raise ScenarioError(f"scenario key `{key}` is set but `vehicle_fmu` is not", key=key)
            return
        self.fmu_spec  # noqa: B018
        check_parameters(self.vehicle_fmu_parameters)
        check_static_load(self.vehicle_fmu_P0)

    @cached_property
    def chain(self) -> ChainParams:
        return self._physics(ChainParams, "m")

    @cached_property
    def linear(self) -> LinearVehicle:
        """The linear vehicle: the chain of m, k, c_vehicle, or the vehicle file's."""
        return chain_vehicle(self.chain) if self.spec is None else self.spec.linear_vehicle()

    @cached_property
    def fmu_spec(self) -> VehicleFmuMap | None:
        """The parsed ``[vehicle_fmu_map]`` of a vehicle FMU, or None for wheelrail's own vehicle."""
        return parse_map(self.vehicle_fmu_map) if self.vehicle_fmu else None


@dataclass(frozen=True)
class ContactSection(_Section):
    """The wheel-rail contact law (the ContactParams defaults)."""

    SECTION: ClassVar[str] = CONTACT
    law: ContactLaw = _CONTACT.law  # key `contact`
    C_H: float = _CONTACT.C_H
    k_c: float = _CONTACT.k_c

    def _check(self) -> None:
        self.params  # noqa: B018

    @cached_property
    def params(self) -> ContactParams:
        return self._physics(ContactParams, "contact")


@dataclass(frozen=True)
class CouplingSection(_Section):
    """The co-simulation coupling (the CouplingConfig defaults)."""

    SECTION: ClassVar[str] = COUPLING
    mode: CouplingMode = _CC.mode  # key `coupling`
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

    def _check(self) -> None:
        self.config  # noqa: B018

    @cached_property
    def config(self) -> CouplingConfig:
        return self._physics(CouplingConfig, "coupling")


@dataclass(frozen=True)
class RunSection(_Section):
    """The start, the time grid, the recorded positions and the backend."""

    SECTION: ClassVar[str] = RUN
    initial: InitialState = InitialState.REST
    # fixed track positions [m] where the rail deflection and bending moment are recorded
    x_obs: tuple[float, ...] = ()
    step: float = 8e-5  # [s]: 0.6 s in 7500 steps; meets 1e-3 on all six built-ins (docs/accuracy.md)
    tend: float = 0.6
    backend: Backend = Backend.FMU
    fmus: FmuKind = FmuKind.AUTO  # the fmu backend's FMUs: standalone (C) or pythonfmu's (wheelrail.host.fmu_kind)
    fmi: FmiVersion = FmiVersion.FMI2  # the standalone FMUs' FMI version (the Python FMUs are FMI 2.0)

    def _check(self) -> None:
        if self.fmi is FmiVersion.FMI3 and self.fmus is FmuKind.PYTHON:
            raise ScenarioError(f'scenario key `fmi` = "3" needs fmus = "standalone" (the Python FMUs are '
                                f'FMI 2.0), got fmus = {self.fmus.value!r}', key="fmi")
        if self.fmus is FmuKind.STANDALONE and self.backend is not Backend.FMU:
            raise ScenarioError(f'scenario key `fmus` = "standalone" runs the fmu backend only, not '
                                f'backend = {self.backend.value!r}', key="fmus")
        if any(not math.isfinite(x) for x in self.x_obs):
            raise ScenarioError(f"scenario key `x_obs` must hold finite track positions in m, got {list(self.x_obs)}",
                                key="x_obs")
        for key in ("step", "tend"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ScenarioError(f"scenario key `{key}` must be > 0 s, got {value!r}", key=key)


#: Section name (:data:`~wheelrail.model.scenario_keys.KEYS`) -> its class, in Scenario's order.
SECTIONS: dict[str, type[_Section]] = {
    TRACK: TrackSection, VEHICLE: VehicleSection, CONTACT: ContactSection, IRREGULARITY: IrregularitySection,
    COUPLING: CouplingSection, RUN: RunSection,
}
