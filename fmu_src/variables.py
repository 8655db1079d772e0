"""The FMUs' variable tables: one row per variable drives registration, units and the
ModelStructure, so each name is written once.

Defaults are the physics dataclasses' defaults (the paper's Table 1) plus v = 100 m/s.
This module is shipped inside both FMUs (as ``fmu_src.variables``): it imports only the
physics packages, never pythonfmu's builder.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Mapping, Union

from cosim_component import InputMode
from track_model.irregularity import Corrugation
from track_model.params import TrackParams
from vehicle_model.params import ChainParams, ContactParams, Gravity, InitialState

Value = Union[float, int, bool, str]

PARAMETER, INPUT, OUTPUT = "parameter", "input", "output"
FIXED, DISCRETE, CONTINUOUS = "fixed", "discrete", "continuous"

#: The paper's vehicle speed [m/s] (Section 3); not part of TrackParams.
DEFAULT_SPEED = 100.0

#: The rail responses the Track FMU knows by name (see wheelrail_track_slave.RAIL_RESPONSES).
TRACK_MODELS = ("quasi-static", "dynamic")

#: Resource file of the Vehicle FMU: {"n_masses": N} for the chain, or {"linear": {...}}
#: for a general linear vehicle (the data of wheelrail.vehicle_file.VehicleSpec.to_config).
VEHICLE_CONFIG = "wheelrail_vehicle_config.json"
#: The key of a general linear vehicle in VEHICLE_CONFIG.
LINEAR_CONFIG = "linear"

#: Exponents of the SI base units of every unit used (FMI 2.0 UnitDefinitions/BaseUnit).
#: N/m1.5 has a half-integer exponent of m, which BaseUnit (integers) cannot express.
UNITS: dict[str, dict[str, int] | None] = {
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m4": {"m": 4},
    "kg/m": {"kg": 1, "m": -1},
    "N/m2": {"kg": 1, "m": -1, "s": -2},
    "N.s/m2": {"kg": 1, "m": -1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m": {"m": 1},
    "s": {"s": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m1.5": None,
}


@dataclass(frozen=True)
class Var:
    """One FMU variable.  ``default`` is the start value (None for outputs); its type
    (float, int, bool or str) gives the FMI type (Real, Integer, Boolean, String), and
    ``integer`` marks an Integer output.  ``depends_on`` names the inputs an output depends
    on directly (feedthrough) for ModelStructure/Outputs."""

    name: str
    causality: str
    variability: str
    unit: str | None
    description: str
    default: Value | None = None
    depends_on: tuple[str, ...] = ()
    integer: bool = False

    @property
    def is_string(self) -> bool:
        return isinstance(self.default, str)

    @property
    def is_boolean(self) -> bool:
        return isinstance(self.default, bool)

    @property
    def is_integer(self) -> bool:
        return self.integer or (isinstance(self.default, int) and not isinstance(self.default, bool))


def _choices(enum_type: type[Enum]) -> str:
    return " | ".join(f'"{m.value}"' for m in enum_type)


def parse_choice(enum_type: type[Enum], name: str, value: object) -> Enum:
    """The member of ``enum_type`` whose value is ``value``, or a ValueError naming ``name``."""
    for member in enum_type:
        if value == member.value:
            return member
    raise ValueError(f"`{name}` must be one of {_choices(enum_type)}, got {value!r}")


_INPUT_MODE = Var(
    "input_mode", PARAMETER, FIXED, None,
    f"How the input is used over a step: {_choices(InputMode)}. "
    '"sample" (standard FMI): the value set at communication point t is the value at t; '
    "outputs read after setting it are recomputed (direct feedthrough). "
    '"step-end": the value set before doStep(t, h) is the value at t + h, '
    "interpolated linearly from the previous accepted value over the step",
    InputMode.SAMPLE.value,
)

_TP, _CORR = TrackParams(), Corrugation()

TRACK_VARIABLES: tuple[Var, ...] = (
    Var("E", PARAMETER, FIXED, "Pa", "Young's modulus of the rail (> 0)", _TP.E),
    Var("I", PARAMETER, FIXED, "m4", "Second moment of area of the rail cross-section (> 0)", _TP.I),
    Var("rho", PARAMETER, FIXED, "kg/m", "Mass of the rail per unit length (> 0)", _TP.rho),
    Var("K0", PARAMETER, FIXED, "N/m2", "Winkler foundation stiffness per unit length (> 0)", _TP.K0),
    Var("c", PARAMETER, FIXED, "N.s/m2", "Viscous damping of the foundation per unit length (>= 0)", _TP.c),
    Var("G_P", PARAMETER, FIXED, "Pa", "Shear modulus of the Pasternak layer, K1 = G_P*H_P (>= 0)", _TP.G_P),
    Var("H_P", PARAMETER, FIXED, "m", "Height of the Pasternak layer (>= 0)", _TP.H_P),
    Var("v", PARAMETER, FIXED, "m/s", "Vehicle speed, 0 <= v < v_cr (critical velocity)", DEFAULT_SPEED),
    Var("e", PARAMETER, FIXED, "m", "Corrugation depth of Eq. 18 (>= 0; 0 = smooth rail)", _CORR.e),
    Var("x_z1", PARAMETER, FIXED, "m", "Position where the corrugation starts", _CORR.x_z1),
    Var("x_z2", PARAMETER, FIXED, "m", "Position where the corrugation ends (>= x_z1)", _CORR.x_z2),
    Var("wavelength", PARAMETER, FIXED, "m", "Corrugation wavelength (> 0; Eq. 18 as printed: 1 m)", _CORR.wavelength),
    Var("profile_file", PARAMETER, FIXED, None,
        'CSV file of (x [m], z [m]) rail profile rows, positive down; when set it replaces '
        'the corrugation; "" = none', ""),
    Var("track_model", PARAMETER, FIXED, None,
        'Rail response: "quasi-static" (Eq. 5, w0 = alpha(0; v) P) | "dynamic" '
        "(moving Green's function; only in builds that include it)", TRACK_MODELS[0]),
    Var("initial", PARAMETER, FIXED, None,
        f"Start of a track with memory: {_choices(InitialState)} (undeflected, or in "
        "equilibrium under the start value of P); no effect on the quasi-static track",
        InitialState.REST.value),
    Var("hold", PARAMETER, FIXED, None,
        'How the rail response takes P over a step: "linear" (first-order hold from the '
        'previous accepted value, second order) | "end" (held at the step-end value, first '
        'order; needed by rigid permanent contact against the dynamic track)', "linear"),
    _INPUT_MODE,
    Var("P", INPUT, CONTINUOUS, "N", "Contact force on the rail at the wheel, positive in compression", 0.0),
    Var("w0", OUTPUT, CONTINUOUS, "m", "Rail deflection under the wheel, positive down", depends_on=("P",)),
    Var("z", OUTPUT, CONTINUOUS, "m", "Rail irregularity under the wheel at x = v t, positive down"),
    Var("u_rail", OUTPUT, CONTINUOUS, "m", "Rail surface displacement under the wheel, w0 + z, positive down",
        depends_on=("P",)),
)


def _chain_default(values: tuple[float, ...], count: int) -> list[float]:
    """Table 1 values for the first entries; beyond them the last Table 1 value repeats."""
    return [values[min(i, len(values) - 1)] for i in range(count)]


def vehicle_variables(n_masses: int = 3) -> tuple[Var, ...]:
    """The Vehicle FMU's variables for a chain of ``n_masses`` masses (mass 1 = wheel)."""
    if isinstance(n_masses, bool) or not isinstance(n_masses, int) or n_masses < 1:
        raise ValueError(f"`n_masses` must be an integer >= 1, got {n_masses!r}")
    chain, contact = ChainParams(), ContactParams()
    n = n_masses
    rows: list[Var] = []
    for i, m in enumerate(_chain_default(chain.m, n), start=1):
        what = "wheel (unsprung mass)" if i == 1 else f"sprung mass {i}"
        rows.append(Var(f"m[{i}]", PARAMETER, FIXED, "kg", f"Mass of the {what} (> 0)", m))
    for i, k in enumerate(_chain_default(chain.k, n - 1), start=1):
        rows.append(Var(f"k[{i}]", PARAMETER, FIXED, "N/m", f"Spring between masses {i} and {i + 1} (> 0)", k))
    for i, c in enumerate(_chain_default(chain.c, n - 1), start=1):
        rows.append(Var(f"c[{i}]", PARAMETER, FIXED, "N.s/m", f"Dashpot between masses {i} and {i + 1} (>= 0)", c))
    rows += [
        Var("C_H", PARAMETER, FIXED, "N/m1.5", "Hertz contact constant, P = C_H xi^1.5 (> 0)", contact.C_H),
        Var("k_c", PARAMETER, FIXED, "N/m", 'Linear contact stiffness for contact = "linear" (> 0)', contact.k_c),
        Var("contact", PARAMETER, FIXED, None,
            '"permanent" (Eq. 7, wheel on the rail, tension allowed) | "linear" (bilateral spring k_c) '
            '| "hertz" (Eq. 16, loss of contact)', contact.law.value),
        Var("gravity", PARAMETER, FIXED, None,
            f'{_choices(Gravity)}: the total weight at the wheel (Eq. 8) or each mass its own weight',
            Gravity.WHEEL.value),
        Var("initial", PARAMETER, FIXED, None,
            f"{_choices(InitialState)}: zero deflections and velocities (the paper) or static equilibrium",
            InitialState.REST.value),
        Var("g", PARAMETER, FIXED, "m/s2", "Gravitational acceleration (> 0)", chain.g),
        _INPUT_MODE,
        Var("u_rail", INPUT, CONTINUOUS, "m", "Rail surface displacement under the wheel, positive down", 0.0),
        Var("P", OUTPUT, CONTINUOUS, "N", "Contact force, positive in compression", depends_on=("u_rail",)),
    ]
    rows += [
        Var(f"w[{i}]", OUTPUT, CONTINUOUS, "m", f"Displacement of mass {i}, positive down", depends_on=("u_rail",))
        for i in range(1, n + 1)
    ]
    return tuple(rows)


def linear_vehicle_variables(config: Mapping[str, Any]) -> tuple[Var, ...]:
    """The Vehicle FMU's variables for a general linear vehicle (``config`` as written by
    wheelrail.vehicle_file.VehicleSpec.to_config): the chain's interface without the
    chain's m, k, c and gravity, whose matrices are in the FMU's resources instead; ``g``
    only when the static loads come from gravity; w[i] described by the DOF names."""
    n, contact = len(config["dofs"]), config["contact"]
    defaults = {"C_H": contact["C_H"], "k_c": contact["k_c"], "contact": contact["law"],
                "initial": config["initial"], "g": config["g"]}
    skip = {"gravity"} | ({"g"} if config["gravity"] is None else set())
    rows = []
    for var in vehicle_variables(n):
        name = var.name.split("[")[0]
        if name in ("m", "k", "c") or var.name in skip:
            continue
        if var.name in defaults:
            var = replace(var, default=defaults[var.name])
        if var.name == "g":
            var = replace(var, description=var.description + f' for the static loads ("{config["gravity"]}")')
        if name == "w":
            i = int(var.name[2:-1])
            what = config["dofs"][i - 1] + (" (wheel in contact)" if i - 1 == config["wheel"] else "")
            detail = config["dof_descriptions"][i - 1]
            var = replace(var, description=f"Displacement of DOF {i}, {what}{': ' + detail if detail else ''}; positive down")
        rows.append(var)
    return tuple(rows)
