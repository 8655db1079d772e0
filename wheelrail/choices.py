"""Choices as str-valued Enums, and the one parser of a choice from its string.

A :class:`Choice` member compares equal to its value (``ContactLaw.HERTZ == "hertz"``),
formats as its value in f-strings and JSON, and is what scenario fields, FMU parameters and
coupling options hold.  :func:`parse_choice` is the only place a string becomes a member.
"""
from __future__ import annotations

from enum import Enum
from typing import TypeVar

E = TypeVar("E", bound=Enum)


class Choice(str, Enum):
    """Base of wheelrail's choices: a str whose value is the member's (see module docstring)."""

    __str__ = str.__str__
    __format__ = str.__format__

    @classmethod
    def allowed(cls) -> str:
        """The allowed values for a message: ``"a" | "b"``."""
        return allowed(cls)


def allowed(enum_type: type[Enum]) -> str:
    """``"a" | "b" | ...``: the values of any Enum, for a one-line message."""
    return " | ".join(f'"{m.value}"' for m in enum_type)


def parse_choice(enum_type: type[E], name: str, value: object, what: str = "") -> E:
    """The member of ``enum_type`` that is or has the value ``value``.

    Raises ``ValueError`` naming ``name`` (``what`` prefixes it, e.g. "scenario key") and
    the allowed values.  Works for any Enum, also the physics packages' own.
    """
    if isinstance(value, enum_type):
        return value
    for member in enum_type:
        if value == member.value:
            return member
    label = f"{what} `{name}`" if what else f"`{name}`"
    raise ValueError(f"{label} must be one of {allowed(enum_type)}, got {value!r}")
