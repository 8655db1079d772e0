"""The master's variable names (FMI 2.0 style: ``P``, ``P[2]``, ``w[1]``) resolved against an
FMU's variables, FMI 2.0 or 3.0.

* FMI 2.0 has scalars only; ``P[2]`` is the name of a scalar (the convention for arrays).
* In FMI 3.0 a name is a scalar's, or names an element of a one-dimensional array variable:
  ``P[2]`` the second element of the array ``P`` (1-based, as in FMI 2.0's convention), ``P``
  alone the only element of an array of size 1 (the standalone FMUs' arrays are arrays also for
  one contact).  A scalar of the literal name comes first.

:func:`element` resolves one name (a one-line :class:`NameProblem` saying what is wrong);
:func:`whole_arrays` says which arrays a set of names covers only in part.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

_ELEMENT = re.compile(r"(.+)\[(\d+)\]")
#: The Float types of each FMI version: what the coupling's variables must be.
FLOAT_TYPES = ("Real", "Float64")


class NameProblem(ValueError):
    """A name that does not resolve (its message, one line, names the variable)."""


@dataclass(frozen=True)
class Element:
    """A resolved name: the FMU's ``variable`` (fmpy's ModelVariable) and, for an element of an
    array variable, its 0-based ``index`` (None: a scalar)."""

    variable: Any
    index: int | None = None

    @property
    def size(self) -> int:
        """The number of values the variable holds (1 for a scalar)."""
        return array_size(self.variable) or 1


def array_size(var: Any) -> int | None:
    """The number of elements of an array variable (fmpy's ``shape``), None for a scalar."""
    dims = getattr(var, "dimensions", None)
    if not dims:
        return None
    return math.prod(getattr(var, "shape", ()) or (0,))


def element(variables: Mapping[str, Any], name: str) -> Element:
    """``name`` in ``variables`` (name -> fmpy ModelVariable), or NameProblem."""
    var = variables.get(name)
    if var is not None:
        size = array_size(var)
        if size is None:
            return Element(var)
        if size == 1 and len(var.shape) == 1:
            return Element(var, 0)
        raise NameProblem(f"`{name}` is an array of {size} elements; name one of them (`{name}[1]` ...)")
    match = _ELEMENT.fullmatch(name)
    array = variables.get(match.group(1)) if match else None
    if array is None or array_size(array) is None:
        raise NameProblem(f"no variable `{name}`")
    base, i = match.group(1), int(match.group(2))
    if len(array.shape) != 1:
        raise NameProblem(f"`{name}`: `{base}` is an array of shape {tuple(array.shape)}; only one-dimensional "
                          "arrays can be coupled")
    if not 1 <= i <= array.shape[0]:
        raise NameProblem(f"`{name}`: the array `{base}` has {array.shape[0]} element(s), numbered from 1")
    return Element(array, i - 1)


def whole_arrays(named: Mapping[str, Element]) -> str | None:
    """Why the names ``named`` (name -> its Element) do not cover each array they touch exactly
    once (None if they do): an array input is set whole, and a per-contact array has one
    element per contact."""
    seen: dict[str, list[int]] = {}
    for e in named.values():
        if e.index is not None:
            seen.setdefault(e.variable.name, []).append(e.index)
    for base, indices in seen.items():
        size = next(e.size for e in named.values() if e.variable.name == base)
        if sorted(indices) != list(range(size)):
            return (f"the array `{base}` has {size} element(s), the coupling names {len(indices)} of them "
                    f"({', '.join(f'{base}[{i + 1}]' for i in sorted(indices))})")
    return None


def resolve_all(variables: Mapping[str, Any], names: Iterable[str]) -> dict[str, Element]:
    """Each of ``names`` resolved (NameProblem for the first that does not)."""
    return {name: element(variables, name) for name in names}
