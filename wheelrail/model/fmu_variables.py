"""The Track and Vehicle FMUs' variable tables: one row per variable drives registration,
units, the ModelStructure and the scenario <-> FMU-parameter mapping, so each name is
written once.

A parameter row names the scenario key it carries (``key``; for the chain's m[i], k[i],
c[i] the list key and the 1-based index in the name); :mod:`wheelrail.model.fmu_parameters`
maps both ways with it.  Defaults are the physics dataclasses' defaults (the paper's
Table 1) plus v = 100 m/s.  Shipped inside every FMU (it is part of the model layer).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping, Union

from track_model.discrete.params import DiscreteTrackParams
from track_model.irregularity import Corrugation
from track_model.params import TrackParams
from track_model.track import Hold
from vehicle_model.params import ChainParams, ContactLaw, ContactParams, Gravity, InitialState

from ..choices import allowed as _choices
from ..cosim.component import InputMode
from ..cosim.interface import FORCE, RAIL, displacement_names, force_names, per_contact, rail_names
from ..errors import ScenarioError
from .choices import TrackModel

Value = Union[float, int, bool, str]

PARAMETER, INPUT, OUTPUT, CALCULATED = "parameter", "input", "output", "calculatedParameter"
FIXED, DISCRETE, CONTINUOUS = "fixed", "discrete", "continuous"

#: The paper's vehicle speed [m/s] (Section 3); not part of TrackParams.
DEFAULT_SPEED = 100.0

#: The most contacts a Track FMU is built for (a train of 8 four-axle cars has 32 wheelsets;
#: the dynamic track's cost grows with the square of the number).
MAX_CONTACTS = 32

#: The longest chain an FMU is built for: a railway vehicle's vertical chain has a handful
#: of masses; beyond this the FMU is a mistake (and N = 1e5 takes minutes to build).
MAX_CHAIN_MASSES = 100

#: Resource file of the Track FMU: {"contacts": n}.
TRACK_CONFIG = "wheelrail_track_config.json"

#: Resource file of the Vehicle FMU: {"n_masses": N} for the chain, or {"linear": {...}}
#: for a general linear vehicle (the data of wheelrail.model.vehicle_file.VehicleSpec.to_config).
VEHICLE_CONFIG = "wheelrail_vehicle_config.json"
#: The key of a general linear vehicle in VEHICLE_CONFIG.
LINEAR_CONFIG = "linear"


@dataclass(frozen=True)
class Var:
    """One FMU variable.  ``default`` is the start value (None for outputs); its type
    (float, int, bool or str) gives the FMI type (Real, Integer, Boolean, String), and
    ``integer`` marks an Integer output.  ``depends_on`` names the inputs an output depends
    on directly (feedthrough) for ModelStructure/Outputs.  ``key`` is the scenario key a
    parameter carries (None: not a scenario key, e.g. input_mode)."""

    name: str
    causality: str
    variability: str
    unit: str | None
    description: str
    default: Value | None = None
    depends_on: tuple[str, ...] = ()
    integer: bool = False
    key: str | None = None

    @property
    def is_string(self) -> bool:
        return isinstance(self.default, str)

    @property
    def is_boolean(self) -> bool:
        return isinstance(self.default, bool)

    @property
    def is_integer(self) -> bool:
        return self.integer or (isinstance(self.default, int) and not isinstance(self.default, bool))


def _param(name: str, unit: str | None, description: str, default: Value, key: str | None = "") -> Var:
    """A fixed parameter carrying scenario ``key`` (default: its own name)."""
    return Var(name, PARAMETER, FIXED, unit, description, default, key=name if key == "" else key)


_INPUT_MODE = Var(
    "input_mode", PARAMETER, FIXED, None,
    f"How the input is used over a step: {_choices(InputMode)}. "
    '"sample" (standard FMI): the value set at communication point t is the value at t; '
    "outputs read after setting it are recomputed (direct feedthrough). "
    '"step-end": the value set before doStep(t, h) is the value at t + h, '
    "interpolated linearly from the previous accepted value over the step",
    InputMode.SAMPLE.value,
)

# -- the per-contact interface (names: wheelrail.cosim.interface) -----------------------------
#: Unit and description of each contact quantity; {wheel} is "the wheel" or "wheel i" (and
#: what the vehicle says of it), {behind} its position behind wheel 1, {w0} and {z} the names.
CONTACT_QUANTITIES: dict[str, tuple[str, str]] = {
    FORCE: ("N", "Contact force on the rail at {wheel}, positive in compression"),
    "w0": ("m", "Rail deflection under {wheel}, positive down"),
    "z": ("m", "Rail irregularity under {wheel} at x = v t{behind}, positive down"),
    RAIL: ("m", "Rail surface displacement under {wheel}, {w0} + {z}, positive down"),
}


def contact_variables(
    quantity: str, causality: str, n_contacts: int, depends_on: tuple[str, ...] = (),
    wheels: tuple[str, ...] = (), behind: tuple[str, ...] = (),
) -> tuple[Var, ...]:
    """The variables of a contact quantity (:data:`CONTACT_QUANTITIES`) for ``n_contacts``:
    the quantity's name for one, name[1..n] for several; inputs start at 0.  ``wheels`` and
    ``behind``, per wheel: how to call it (default "wheel i") and its distance behind wheel 1
    (default "a[i]", the Track FMU's parameter)."""
    unit, text = CONTACT_QUANTITIES[quantity]
    w0, z = per_contact("w0", n_contacts), per_contact("z", n_contacts)
    rows = []
    for i, name in enumerate(per_contact(quantity, n_contacts)):
        one = n_contacts == 1
        wheel = "the wheel" if one else (wheels[i] if wheels else f"wheel {i + 1}")
        after = "" if one else f" - {behind[i] if behind else f'a[{i + 1}]'}"
        rows.append(Var(name, causality, CONTINUOUS, unit, text.format(wheel=wheel, behind=after, w0=w0[i], z=z[i]),
                        0.0 if causality == INPUT else None, depends_on))
    return tuple(rows)


def track_interface(n_contacts: int = 1) -> tuple[Var, ...]:
    """The Track FMU's coupling variables: input(s) P, outputs w0, z, u_rail, every w0 and
    u_rail depending on every P (the rail couples the wheels)."""
    forces = force_names(n_contacts)
    return (*contact_variables(FORCE, INPUT, n_contacts), *contact_variables("w0", OUTPUT, n_contacts, forces),
            *contact_variables("z", OUTPUT, n_contacts), *contact_variables(RAIL, OUTPUT, n_contacts, forces))


def vehicle_interface(n_contacts: int = 1, wheels: tuple[str, ...] = ()) -> tuple[Var, ...]:
    """A Vehicle FMU's coupling variables: input(s) u_rail, output(s) P, every P depending on
    every u_rail (``wheels``: see :func:`contact_variables`)."""
    return (*contact_variables(RAIL, INPUT, n_contacts, wheels=wheels),
            *contact_variables(FORCE, OUTPUT, n_contacts, rail_names(n_contacts), wheels=wheels))


def displacement_variables(descriptions: tuple[str, ...], depends_on: tuple[str, ...] = ()) -> tuple[Var, ...]:
    """The vehicle's outputs w[1..n] [m], one description each."""
    return tuple(Var(name, OUTPUT, CONTINUOUS, "m", text, depends_on=depends_on)
                 for name, text in zip(displacement_names(len(descriptions)), descriptions))


_TP, _CORR = TrackParams(), Corrugation()

_DTP = DiscreteTrackParams()
#: The discrete track's parameters (track_model = "discrete"; the defaults are ballasted-uic60).
DISCRETE_PARAMETERS: tuple[Var, ...] = (
    _param("track_file", None, "Discrete track: the track file the keys below came from (a shipped one by bare "
                               "name; the parameters' own values win over it); \"\" = none", ""),
    _param("rail_beam", None, 'Discrete track: the rail\'s beam theory, "timoshenko" | "euler-bernoulli"',
           _DTP.rail.value),
    _param("rail_E", "Pa", "Discrete track: Young's modulus of the rail (> 0)", _DTP.E),
    _param("rail_G", "Pa", "Discrete track: shear modulus of the rail (> 0)", _DTP.G),
    _param("rail_kappa", "1", "Discrete track: shear coefficient of the rail (> 0, <= 1)", _DTP.kappa),
    _param("rail_A", "m2", "Discrete track: cross-section area of the rail (> 0)", _DTP.A),
    _param("rail_I", "m4", "Discrete track: second moment of area of the rail (> 0)", _DTP.I),
    _param("rail_density", "kg/m3", "Discrete track: density of the rail steel (> 0; not a mass per length)",
           _DTP.rho),
    _param("rail_beta", "s", "Discrete track: Kelvin-Voigt rail damping, E(1 + rail_beta d/dt) (>= 0)", _DTP.beta_r),
    _param("sleeper_spacing", "m", "Discrete track: sleeper spacing (> 0)", _DTP.d),
    _param("pad_k", "N/m", "Discrete track: rail pad stiffness (> 0)", _DTP.k_p),
    _param("pad_c", "N.s/m", "Discrete track: rail pad damping (>= 0)", _DTP.c_p),
    _param("sleeper_mass", "kg", "Discrete track: half-sleeper mass (> 0)", _DTP.m_s),
    _param("ballast_k", "N/m", "Discrete track: ballast stiffness under a half-sleeper (> 0)", _DTP.k_b),
    _param("ballast_c", "N.s/m", "Discrete track: ballast damping under a half-sleeper (>= 0)", _DTP.c_b),
    _param("bay_x0", "m", "Discrete track: wheel 1's position at t = 0 past a sleeper (0: above a sleeper, "
                          "sleeper_spacing/2: mid-span)", 0.0),
)
TRACK_PARAMETERS: tuple[Var, ...] = (
    _param("E", "Pa", "Young's modulus of the rail (> 0)", _TP.E),
    _param("I", "m4", "Second moment of area of the rail cross-section (> 0)", _TP.I),
    _param("rho", "kg/m", "Mass of the rail per unit length (> 0)", _TP.rho),
    _param("K0", "N/m2", "Winkler foundation stiffness per unit length (> 0)", _TP.K0),
    _param("c", "N.s/m2", "Viscous damping of the foundation per unit length (>= 0)", _TP.c),
    _param("G_P", "Pa", "Shear modulus of the Pasternak layer, K1 = G_P*H_P (>= 0)", _TP.G_P),
    _param("H_P", "m", "Height of the Pasternak layer (>= 0)", _TP.H_P),
    _param("v", "m/s", "Vehicle speed, 0 <= v < v_cr (critical velocity)", DEFAULT_SPEED),
    _param("e", "m", "Corrugation depth of Eq. 18 (>= 0; 0 = smooth rail)", _CORR.e),
    _param("x_z1", "m", "Position where the corrugation starts", _CORR.x_z1),
    _param("x_z2", "m", "Position where the corrugation ends (>= x_z1)", _CORR.x_z2),
    _param("wavelength", "m", "Corrugation wavelength (> 0; Eq. 18 as printed: 1 m)", _CORR.wavelength),
    _param("profile_file", None,
        'CSV file of (x [m], z [m]) rail profile rows, positive down; when set it replaces '
        'the corrugation; "" = none', ""),
    _param("track_model", None,
        'Rail response: "quasi-static" (Eq. 5, w0 = alpha(0; v) P) | "dynamic" '
        "(the moving Green's function, realised with O(1) cost per step) | \"discrete\" (a rail on pads, "
        "sleepers and ballast every sleeper_spacing; the keys rail_* .. bay_x0)", TrackModel.QUASI_STATIC.value),
    *DISCRETE_PARAMETERS,
    _param("initial", None,
        f"Start of a track with memory: {_choices(InitialState)} (undeflected, or in "
        "equilibrium under the start value of P); no effect on the quasi-static track",
        InitialState.REST.value),
    _param("hold", None,
        'How the rail response takes P over a step: "linear" (first-order hold from the '
        'previous accepted value, second order) | "end" (held at the step-end value, first '
        'order; needed by rigid permanent contact against the dynamic track)', Hold.LINEAR.value,
        key="track_hold"),
    _param("psd", None,
        'Random irregularity: "" (none) | a track spectrum, "fra-1".."fra-6" (US FRA classes, 6 best) | '
        '"ore-low" | "ore-high" (ORE B176); its realisation of `seed` is added to the corrugation or profile', ""),
    _param("seed", None, "Seed of the random irregularity's realisation (integer >= 0; same seed, same "
                         "profile on any machine)", 0),
    _param("lambda_min", "m", "Shortest wavelength of the random irregularity (> 0)", 1.0),
    _param("lambda_max", "m", "Longest wavelength of the random irregularity (> lambda_min)", 120.0),
    _param("psd_ramp", "m", "The random irregularity fades in from x = 0 over this length by a raised cosine "
                            "(>= 0; 0 = not)", 10.0),
    _param("wheel_radius", "m", "Wheel radius, for the wheel flats (> 0)", 0.46),
    _INPUT_MODE,
)
#: The Track FMU's variables for one contact, without the wheel flats.
TRACK_VARIABLES: tuple[Var, ...] = (*TRACK_PARAMETERS, *track_interface(1))


def _flat_rows(n: int) -> list[Var]:
    """The wheel flats of n contacts, flat_length[i], flat_depth[i], flat_x0[i] (0 = no flat)."""
    rows = []
    for key, unit, text in (
        ("flat_length", "m", "Length of the flat on wheel {i} (>= 0; 0 = no flat)"),
        ("flat_depth", "m", "Depth of the flat on wheel {i} (>= 0; 0 = flat_length^2/(16 wheel_radius))"),
        ("flat_x0", "m", "Position of wheel {i} at which its flat first meets the rail"),
    ):
        rows += [_param(f"{key}[{i}]", unit, text.format(i=i), 0.0, key=key) for i in range(1, n + 1)]
    return rows


def track_variables(n_contacts: int = 1) -> tuple[Var, ...]:
    """The Track FMU's variables for ``n_contacts`` wheels: :data:`TRACK_VARIABLES` for one
    (the interface P, w0, z, u_rail), for several the same parameters plus the offsets
    a[2..n] of the trailing wheels, and the FMI arrays P[i], w0[i], z[i], u_rail[i] with
    every w0[i] and u_rail[i] depending on every P[j] (the rail couples the wheels)."""
    if isinstance(n_contacts, bool) or not isinstance(n_contacts, int) or not 1 <= n_contacts <= MAX_CONTACTS:
        raise ScenarioError(f"`contacts` must be an integer in 1..{MAX_CONTACTS}, got {n_contacts!r}", key="contacts")
    flats = _flat_rows(n_contacts)
    if n_contacts == 1:
        return (*TRACK_PARAMETERS, *flats, *track_interface(1))
    n = n_contacts
    rows = list(TRACK_PARAMETERS)
    rows += [_param(f"a[{i}]", "m", f"How far wheel {i} trails wheel 1 (> a[{i - 1}]; a[1] = 0)", 2.5 * (i - 1),
                    key="trailing") for i in range(2, n + 1)]
    rows += flats
    rows.append(_param("coupling_tol", None, "Dynamic track: error bound of the wheel-to-wheel couplings "
                       "relative to alpha(0; v), in (0, 0.1); a coupling below it at every frequency is dropped",
                       1e-4))
    return (*rows, *track_interface(n))


def _chain_default(values: tuple[float, ...], count: int) -> list[float]:
    """Table 1 values for the first entries; beyond them the last Table 1 value repeats."""
    return [values[min(i, len(values) - 1)] for i in range(count)]


def vehicle_variables(n_masses: int = 3) -> tuple[Var, ...]:
    """The Vehicle FMU's variables for a chain of ``n_masses`` masses (mass 1 = wheel)."""
    if isinstance(n_masses, bool) or not isinstance(n_masses, int) or not 1 <= n_masses <= MAX_CHAIN_MASSES:
        raise ScenarioError(f"`n_masses` must be an integer in 1..{MAX_CHAIN_MASSES}, got {n_masses!r}")
    chain, contact = ChainParams(), ContactParams()
    n = n_masses
    rows: list[Var] = []
    for i, m in enumerate(_chain_default(chain.m, n), start=1):
        what = "wheel (unsprung mass)" if i == 1 else f"sprung mass {i}"
        rows.append(_param(f"m[{i}]", "kg", f"Mass of the {what} (> 0)", m, key="m"))
    for i, k in enumerate(_chain_default(chain.k, n - 1), start=1):
        rows.append(_param(f"k[{i}]", "N/m", f"Spring between masses {i} and {i + 1} (> 0)", k, key="k"))
    for i, c in enumerate(_chain_default(chain.c, n - 1), start=1):
        rows.append(_param(f"c[{i}]", "N.s/m", f"Dashpot between masses {i} and {i + 1} (>= 0)", c, key="c_vehicle"))
    rows += [
        _param("C_H", "N/m1.5", "Hertz contact constant, P = C_H xi^1.5 (> 0)", contact.C_H),
        _param("k_c", "N/m", 'Linear contact stiffness for contact = "linear" (> 0)', contact.k_c),
        _param("contact", None,
            '"permanent" (Eq. 7, wheel on the rail, tension allowed) | "linear" (bilateral spring k_c) '
            '| "hertz" (Eq. 16, loss of contact)', ContactLaw(contact.law).value),
        _param("gravity", None,
            f'{_choices(Gravity)}: the total weight at the wheel (Eq. 8) or each mass its own weight',
            Gravity.WHEEL.value),
        _param("initial", None,
            f"{_choices(InitialState)}: zero deflections and velocities (the paper) or static equilibrium",
            InitialState.REST.value),
        _param("g", "m/s2", "Gravitational acceleration (> 0)", chain.g),
        _INPUT_MODE,
        *vehicle_interface(1),
    ]
    rows += displacement_variables(tuple(f"Displacement of mass {i}, positive down" for i in range(1, n + 1)),
                                   rail_names(1))
    return tuple(rows)


def linear_vehicle_variables(config: Mapping[str, Any]) -> tuple[Var, ...]:
    """The Vehicle FMU's variables for a general linear vehicle (``config`` as written by
    wheelrail.vehicle_file.VehicleSpec.to_config): the chain's interface without the
    chain's m, k, c and gravity, whose matrices are in the FMU's resources instead; ``g``
    only when the static loads come from gravity; w[i] described by the DOF names."""
    n, contact = len(config["dofs"]), config["contact"]
    wheels = config.get("wheels") or [config["wheel"]]
    if len(wheels) > 1:
        return _multi_wheel_variables(config, wheels)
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
        if var.name == "g":  # the vehicle file's own g, not the scenario's (chain only)
            var = replace(var, key=None,
                          description=var.description + f' for the static loads ("{config["gravity"]}")')
        if name == "w":
            i = int(var.name[2:-1])
            what = config["dofs"][i - 1] + (" (wheel in contact)" if i - 1 == config["wheel"] else "")
            detail = config["dof_descriptions"][i - 1]
            var = replace(var, description=f"Displacement of DOF {i}, {what}{': ' + detail if detail else ''}; "
                                           f"positive down")
        rows.append(var)
    return tuple(rows)


def _multi_wheel_variables(config: Mapping[str, Any], wheels: list[int]) -> tuple[Var, ...]:
    """A general vehicle with several wheels: the one-wheel interface's parameters, the
    wheels' positions a[2..n] (calculated parameters: a property of the vehicle, for the
    master to check against the track's), inputs u_rail[i], outputs P[i] and w[1..n], every
    output depending on every input."""
    n, m = len(config["dofs"]), len(wheels)
    one = {"dofs": config["dofs"], "dof_descriptions": config["dof_descriptions"], "contact": config["contact"],
           "initial": config["initial"], "g": config["g"], "gravity": config["gravity"], "wheel": wheels[0]}
    rails = rail_names(m)
    rows = [v for v in linear_vehicle_variables(one) if v.causality == PARAMETER]
    rows += [Var(f"a[{i}]", CALCULATED, FIXED, "m", f"How far wheel {i} (DOF {wheels[i - 1] + 1}, "
                 f"{config['dofs'][wheels[i - 1]]}) trails wheel 1: the vehicle's contact position",
                 float(config["positions"][i - 1])) for i in range(2, m + 1)]
    named = tuple(f"wheel {i} (DOF {d + 1}, {config['dofs'][d]})" for i, d in enumerate(wheels, start=1))
    rows += vehicle_interface(m, named)
    texts = []
    for i in range(1, n + 1):
        what = config["dofs"][i - 1] + (f" (wheel {wheels.index(i - 1) + 1} in contact)" if i - 1 in wheels else "")
        detail = config["dof_descriptions"][i - 1]
        texts.append(f"Displacement of DOF {i}, {what}{': ' + detail if detail else ''}; positive down")
    return (*rows, *displacement_variables(tuple(texts), rails))
