"""The vocabulary of every scenario choice, each an Enum defined once.

Scenario fields hold these members (str-valued: ``scenario.contact.law == "hertz"`` holds).
Physics choices come from the physics packages, coupling choices from the co-simulation
core; the model adds its own (track model, irregularity, backend).
"""
from __future__ import annotations

from enum import Enum

from track_model.discrete.params import RailKind
from track_model.track import Hold
from vehicle_model.params import ContactLaw, Gravity, InitialState

from ..choices import Choice
from ..cosim.component import InputMode
from ..cosim.coupling.config import CouplingMode, OnNonConvergence, Ordering, UpdateKind

__all__ = [
    "TrackModel", "IrregularityKind", "Backend", "Hold", "RailKind", "ContactLaw", "Gravity", "InitialState",
    "FmuKind", "FmiVersion", "InputMode", "CouplingMode", "Ordering", "UpdateKind", "OnNonConvergence", "FIELD_CHOICES",
]


class TrackModel(Choice):
    """The rail response at the contact."""

    QUASI_STATIC = "quasi-static"  # Eq. 5: w0 = alpha(0; v) P, a spring
    DYNAMIC = "dynamic"  # the moving Green's function h(t), realised O(1) per step
    DISCRETE = "discrete"  # a rail on pads, sleepers and ballast every d (track_model.discrete)


class IrregularityKind(Choice):
    """What excites the contact besides the static load."""

    NONE = "none"
    CORRUGATION = "corrugation"  # Eq. 18 with e, x_z1, x_z2, wavelength
    PROFILE = "profile"  # a measured (x, z) profile, CSV file `profile_file`
    PSD = "psd"  # a random realisation of the spectrum `psd` alone (with the others: set `psd`)


class Backend(Choice):
    """How a run executes the two subsystems."""

    FMU = "fmu"  # Track.fmu and Vehicle.fmu through fmpy
    DIRECT = "direct"  # the same physics in-process
    BATCH = "batch"  # the same physics in-process, many one-wheel cases in lockstep (wheelrail.model.batch)


class FmuKind(Choice):
    """Which FMUs the fmu backend runs."""

    AUTO = "auto"  # the default: the kind built in --fmu-dir, else standalone where a C compiler is, else python
    PYTHON = "python"  # pythonfmu slaves: the physics in Python inside each FMU
    STANDALONE = "standalone"  # C99 and data only (fmu_src.standalone_build; no Python at run time)


class FmiVersion(Choice):
    """The FMI version of the standalone FMUs (``fmi = 2`` or ``3`` in a TOML, ``--fmi`` on the CLI)."""

    FMI2 = "2"  # FMI 2.0 co-simulation: per-contact variables P[1]..P[n]
    FMI3 = "3"  # FMI 3.0 co-simulation: per-contact arrays, n_contacts a structural parameter

    @property
    def standard(self) -> str:
        """The fmiVersion attribute of a modelDescription.xml: "2.0" | "3.0"."""
        return f"{self.value}.0"


#: Scenario field -> its Enum.
FIELD_CHOICES: dict[str, type[Enum]] = {
    "track_model": TrackModel,
    "track_hold": Hold,
    "rail_beam": RailKind,
    "irregularity": IrregularityKind,
    "contact": ContactLaw,
    "gravity": Gravity,
    "initial": InitialState,
    "coupling": CouplingMode,
    "ordering": Ordering,
    "update": UpdateKind,
    "on_nonconvergence": OnNonConvergence,
    "backend": Backend,
    "fmus": FmuKind,
    "fmi": FmiVersion,
}
