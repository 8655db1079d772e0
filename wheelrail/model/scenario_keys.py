"""The flat scenario keys: which section of :class:`~wheelrail.model.scenario.Scenario` holds
each one, and the checks that turn a user's value into a field's value.

A scenario file (or dict) is one flat table of keys; :class:`Scenario` groups them into
sections (:mod:`wheelrail.model.scenario_sections`).  :data:`KEYS` is the one table of flat
key -> (section, field): ``s.get("v")`` is ``s.track.v``, ``s.get("c_vehicle")`` is
``s.vehicle.c``.  A section's field has the name of the key, or of the physics field it feeds
where the key is spelled otherwise (``contact`` -> ``law``, ``coupling`` -> ``mode``).
Errors are one-line :class:`ScenarioError`\\ s naming the key the user wrote.
"""
from __future__ import annotations

import copy
import re
from typing import Any, Callable, Mapping, TypeVar

from ..choices import parse_choice
from ..errors import ScenarioError
from .choices import FIELD_CHOICES

T = TypeVar("T")

TRACK, IRREGULARITY, VEHICLE, CONTACT, RUN, COUPLING = "track", "irregularity", "vehicle", "contact", "run", "coupling"

#: The one table of flat scenario key -> (section, field), in the order of the flat dicts
#: (:meth:`Scenario.to_dict`, WheelRail.fmu's variables follow it).
KEYS: dict[str, tuple[str, str]] = {
    **{key: (TRACK, key) for key in ("E", "I", "rho", "K0", "c", "G_P", "H_P", "v", "track_model", "track_hold",
                                     "coupling_tol")},
    # the discrete track (track_model = "discrete"; wheelrail.model.scenario_sections.DISCRETE_KEYS)
    **{key: (TRACK, key) for key in ("track_file", "rail_beam", "rail_E", "rail_G", "rail_kappa", "rail_A",
                                     "rail_I", "rail_density", "rail_beta", "sleeper_spacing", "pad_k", "pad_c",
                                     "sleeper_mass", "ballast_k", "ballast_c", "bay_x0")},
    "irregularity": (IRREGULARITY, "kind"),
    **{key: (IRREGULARITY, key) for key in ("e", "x_z1", "x_z2", "wavelength", "profile_file", "psd", "seed",
                                            "lambda_min", "lambda_max", "psd_ramp", "flat_length", "flat_depth",
                                            "flat_x0", "wheel_radius")},
    "m": (VEHICLE, "m"),
    "k": (VEHICLE, "k"),
    "c_vehicle": (VEHICLE, "c"),  # the track's damping is `c`
    "g": (VEHICLE, "g"),
    "contact": (CONTACT, "law"),
    "C_H": (CONTACT, "C_H"),
    "k_c": (CONTACT, "k_c"),
    "gravity": (VEHICLE, "gravity"),
    "initial": (RUN, "initial"),
    **{key: (VEHICLE, key) for key in ("vehicle_file", "vehicle_fmu", "vehicle_fmu_map", "vehicle_fmu_parameters",
                                       "vehicle_fmu_P0")},
    **{key: (RUN, key) for key in ("x_obs", "step", "tend")},
    "coupling": (COUPLING, "mode"),
    **{key: (COUPLING, key) for key in ("ordering", "update", "rtol", "atol_P", "atol_u", "max_iterations", "omega",
                                        "reuse", "extrapolation", "on_nonconvergence", "bracket")},
    "backend": (RUN, "backend"),
    "fmus": (RUN, "fmus"),  # the fmu backend's kind of FMU: python | standalone (C)
    "fmi": (RUN, "fmi"),  # the standalone FMUs' FMI version: 2 | 3
}
#: Every flat scenario key: the scenario's own two, then :data:`KEYS`.
FIELD_NAMES: tuple[str, ...] = ("name", "description", *KEYS)


def section_keys(section: str) -> dict[str, str]:
    """Field -> flat key of the section ``section`` (from :data:`KEYS`)."""
    return {name: key for key, (where, name) in KEYS.items() if where == section}


_NAMED = re.compile(r"`(\w+)(\[\d+\])?`")  # a field in a physics message: `name` or `name[i]`


def checked(key: str, build: Callable[[], T], renamed: Mapping[str, str] | None = None) -> T:
    """``build()``; a physics ValueError becomes a ScenarioError naming the scenario key: each
    field the message names is renamed by ``renamed`` (field -> key of a section, where they
    differ), and the key is the first one if it is a scenario key, else ``key``."""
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


def typed(key: str, kind: str, val: Any) -> Any:
    """``val`` checked (and normalised) for a field of type ``kind``; ScenarioError otherwise."""
    if key in FIELD_CHOICES:
        if isinstance(val, int) and not isinstance(val, bool):  # `fmi = 3`: a choice spelt as a number
            val = str(val)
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
