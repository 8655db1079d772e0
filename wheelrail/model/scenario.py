"""Scenarios: every model, irregularity, time and coupling setting, in six sections.

A scenario is a TOML file (or a dict) of flat keys; the built-ins are TOML files in
``wheelrail/model/scenarios`` (read by :mod:`wheelrail.io.scenario_files`).  :class:`Scenario`
holds its name, its description and six sections (:mod:`wheelrail.model.scenario_sections`):
``track``, ``vehicle``, ``contact``, ``irregularity``, ``coupling`` and ``run``;
:data:`~wheelrail.model.scenario_keys.KEYS` is the one table of which flat key lives where
(``scenario.track.v``, ``scenario.vehicle.c`` for ``c_vehicle``; ``scenario.get(key)`` by
flat key).  The flat mapping goes in through :func:`build`, with what the files the keys name
hold (:class:`~wheelrail.model.scenario_inputs.Inputs`, read by the I/O layer:
:func:`wheelrail.io.scenario_files.read_inputs`; the model layer opens no file), and comes out
of :meth:`Scenario.to_dict`.
Choice fields hold Enum members (:mod:`wheelrail.model.choices`), which compare equal to
their strings.  Unknown keys and bad values raise a one-line :class:`ScenarioError` naming
the key and what is allowed; a scenario, once built, is trusted.

The physics objects are built by their section (``track.params``, ``vehicle.chain``,
``vehicle.linear``, ``contact.params``, ``coupling.config``, ``irregularity.model``); the
facts that take several sections are the scenario's (:attr:`Scenario.P0`, ``alpha0``,
``w_static``, ``n_contacts``, ``n_masses``, ``trailing``, :meth:`Scenario.body_dof`).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any, Mapping

from track_model import receptance

from ..errors import ScenarioError
from .choices import FIELD_CHOICES, TrackModel
from .irregularities import check_flats, check_random, normalise_flats
from .scenario_inputs import Inputs, check_inputs
from .scenario_keys import FIELD_NAMES, KEYS, section_keys
from .scenario_sections import (
    SECTIONS, ContactSection, CouplingSection, IrregularitySection, RunSection, TrackSection, VehicleSection,
)
from .vehicle_fmu import VEHICLE_FMU_KEYS

__all__ = ["Scenario", "build", "check_keys", "FIELD_NAMES", "FIELD_TYPES", "KEYS"]


@dataclass(frozen=True)
class Scenario:
    """A complete run description (SI units).  Defaults: Table 1, v = 100 m/s, N = 3,
    Hertz contact, the paper's gravity (P0 at the wheel), start from rest, 0.6 s."""

    name: str = "custom"
    description: str = ""
    track: TrackSection = field(default_factory=TrackSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    contact: ContactSection = field(default_factory=ContactSection)
    irregularity: IrregularitySection = field(default_factory=IrregularitySection)
    coupling: CouplingSection = field(default_factory=CouplingSection)
    run: RunSection = field(default_factory=RunSection)

    def __post_init__(self) -> None:
        """The checks that take several sections (each section checked its own keys)."""
        for key in ("name", "description"):
            if not isinstance(getattr(self, key), str):
                raise ScenarioError(f"scenario key `{key}` must be a string, got {getattr(self, key)!r}", key=key)
        for section, cls in SECTIONS.items():
            if not isinstance(getattr(self, section), cls):  # flat keys go through build()
                raise TypeError(f"Scenario.{section} must be a {cls.__name__}, got {getattr(self, section)!r}")
        if not self.vehicle.vehicle_fmu and not self.P0 > 0:
            raise ScenarioError(f"the vehicle's total static load P0 must be > 0 N, got {self.P0!r}",
                                key="vehicle_file" if self.vehicle.vehicle_file else "m")
        irr, v, step = self.irregularity, self.track.v, self.run.step
        check_random(irr.psd, irr.kind, irr.seed, irr.lambda_min, irr.lambda_max, v, step, irr.psd_ramp)
        check_flats(irr.flat_length, irr.flat_depth, irr.flat_x0, irr.wheel_radius, self.n_contacts, v, step)
        flats = dict(zip(("flat_length", "flat_depth", "flat_x0"),
                         normalise_flats(irr.flat_length, irr.flat_depth, irr.flat_x0)))
        if any(getattr(irr, name) != value for name, value in flats.items()):  # one spelling per set of flats
            object.__setattr__(self, "irregularity", _replaced(irr, flats))

    def get(self, key: str) -> Any:
        """The value of the flat scenario key ``key`` (:data:`KEYS` says where it lives)."""
        if key in ("name", "description"):
            return getattr(self, key)
        section, name = KEYS[key]
        return getattr(getattr(self, section), name)

    # -- facts of several sections -------------------------------------------------------
    def body_dof(self) -> int:
        """0-based index of the car body, where WheelRail.fmu's F_ext acts: the top mass
        of the chain (mass N), or the vehicle file's `body`."""
        if self.vehicle.vehicle_fmu:
            raise ScenarioError("WheelRail.fmu couples wheelrail's own vehicles, not a `vehicle_fmu` "
                                "(export the scenario as SSP instead)", key="vehicle_fmu")
        spec = self.vehicle.spec
        return len(self.vehicle.m) - 1 if spec is None else spec.body

    @property
    def n_masses(self) -> int:
        """Number of vehicle degrees of freedom (outputs w[1..n]; a vehicle FMU's mapped outputs)."""
        if self.vehicle.fmu_spec is not None:
            return len(self.vehicle.fmu_spec.outputs)
        spec = self.vehicle.spec
        return len(self.vehicle.m) if spec is None else spec.n

    @property
    def n_contacts(self) -> int:
        """Number of wheels in contact with the rail."""
        if self.vehicle.fmu_spec is not None:
            return self.vehicle.fmu_spec.n_contacts
        spec = self.vehicle.spec
        return 1 if spec is None else spec.n_contacts

    @property
    def trailing(self) -> tuple[float, ...]:
        """a_i [m]: how far wheel i trails the leading wheel (the vehicle's contact positions)."""
        if self.vehicle.fmu_spec is not None:
            return self.vehicle.fmu_spec.positions
        spec = self.vehicle.spec
        return (0.0,) if spec is None else spec.positions

    @cached_property
    def P0(self) -> float:
        """Static load per wheel [N]: (m1 + ... + mN) g for the chain, the vehicle's total
        static load over its number of wheels for a vehicle file (each wheel's share for a
        symmetric vehicle).  A vehicle FMU's is `vehicle_fmu_P0`, NaN until a run measures it
        (:func:`wheelrail.host.foreign_vehicle.with_static_load`)."""
        if self.vehicle.vehicle_fmu:
            return self.vehicle.vehicle_fmu_P0 if self.vehicle.vehicle_fmu_P0 > 0 else math.nan
        return self.vehicle.linear.total_load / self.n_contacts

    @cached_property
    def alpha0(self) -> float:
        """alpha(0; v) [m/N] (Eq. 5-6): the steady receptance at the scenario's speed, computed once
        (the quasi-static track's response and the normalisation share it); for the discrete
        track the static compliance k^-1(bay_x0) (the normalisation's)."""
        if self.track.track_model == TrackModel.DISCRETE:  # its static compliance at wheel 1's start
            from track_model.discrete.frequency import static_compliance

            return float(static_compliance(self.track.discrete, [self.track.bay_x0])[0])
        return receptance.alpha0(self.track.params, self.track.speed)

    @cached_property
    def w_static(self) -> float:
        """The paper's normalisation P0 * I(v)/2pi = P0 alpha(0; v) [m]: the single-wheel
        static deflection under the static load per wheel."""
        return self.P0 * self.alpha0

    # -- conversion --------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The flat keys as plain data (str, numbers, lists, tables): what a TOML or JSON file
        holds, in :data:`KEYS`' order.  The vehicle FMU keys are left out when no vehicle FMU is
        set (the dicts of other scenarios stay as they were), and so are the keys whose value
        the `track_file` gives."""
        out: dict[str, Any] = {}
        filed = self.track.file_values or {}
        for key in FIELD_NAMES:
            if key in VEHICLE_FMU_KEYS and not self.vehicle.vehicle_fmu:
                continue
            value = self.get(key)
            if key in filed and value == filed[key]:
                continue  # the track file's value: a changed `track_file` brings its own
            out[key] = value.value if key in FIELD_CHOICES else list(value) if isinstance(value, tuple) else (
                copy.deepcopy(value) if isinstance(value, dict) else value)
        return out

    def inputs(self) -> Inputs:
        """What this scenario holds of the files its keys name (:meth:`replace` keeps it)."""
        v, irr, track = self.vehicle, self.irregularity, self.track
        read = {key: path for key, path, held in (
            ("vehicle_file", v.vehicle_file, v.spec), ("profile_file", irr.profile_file, irr.profile),
            ("vehicle_fmu", v.vehicle_fmu, v.vehicle_fmu), ("track_file", track.track_file, track.file_values),
        ) if path and held}
        return Inputs(v.spec, irr.profile, track.file_values, read)

    def replace(self, inputs: Inputs | None = None, **changes: Any) -> "Scenario":
        """This scenario with the flat keys ``changes``, checked as by :func:`build`.  The contents
        of its files are kept; a changed file key needs its file read: ``inputs`` (what every file
        of the new keys holds), or :func:`wheelrail.io.scenario_files.replaced`, which reads them;
        else a ScenarioError names the key."""
        return build({**self.to_dict(), **changes}, self.inputs() if inputs is None else inputs)


def _replaced(section: Any, changes: Mapping[str, Any]) -> Any:
    """``section`` with the fields ``changes``, its loaded contents kept."""
    values = {f.name: getattr(section, f.name) for f in fields(section)}
    return type(section)(**{**values, **changes})


#: Scenario key -> its declared type ("float", "int", "bool", "str", "tuple[float, ...]" or an Enum name).
FIELD_TYPES: dict[str, str] = {
    "name": "str", "description": "str",
    **{key: str({f.name: f.type for f in fields(SECTIONS[section])}[name]) for key, (section, name) in KEYS.items()},
}
# the one table and the sections' fields agree (a field without a row, or a row without a field, fails here)
if {(s, f.name) for s, cls in SECTIONS.items() for f in fields(cls) if not f.metadata.get("loaded")} != set(
        KEYS.values()):
    raise TypeError("wheelrail.model.scenario_keys.KEYS and the scenario sections' fields disagree")


def check_keys(data: Mapping[str, Any]) -> None:
    """Refuse a key of ``data`` that is no scenario key (ScenarioError naming it)."""
    for key in data:
        if key not in FIELD_NAMES:
            raise ScenarioError(f"unknown scenario key `{key}`; allowed keys: {', '.join(FIELD_NAMES)}", key=key)


def build(data: Mapping[str, Any], inputs: Inputs | None = None) -> Scenario:
    """A scenario from a flat mapping of its keys (unknown keys refused, naming them) and what
    the files they name hold, ``inputs`` (read by :func:`wheelrail.io.scenario_files.read_inputs`;
    required when a file key is set: a ScenarioError names the key otherwise).  This function
    opens no file.  A ``scenario = NAME`` parent is resolved by
    :func:`wheelrail.io.scenario_files.from_dict`."""
    check_keys(data)
    inputs = check_inputs(data, Inputs() if inputs is None else inputs)
    loaded = {"vehicle": {"spec": inputs.spec}, "irregularity": {"profile": inputs.profile},
              "track": {"file_values": inputs.track}}
    sections = {}
    for section, cls in SECTIONS.items():
        keys = section_keys(section)
        given = {**inputs.track, **data} if section == "track" and inputs.track else data  # the scenario's win
        values = {name: given[key] for name, key in keys.items() if key in given}
        sections[section] = cls(**values, **loaded.get(section, {}))
    own = {key: data[key] for key in ("name", "description") if key in data}
    return Scenario(**own, **sections)
