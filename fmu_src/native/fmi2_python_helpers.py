"""What the native layer (``fmi2_python.c``) says in Python: find the slave class, read its
variable table, describe an exception.

Shipped in every FMU's resources (``compile.HELPERS_FILE``) and run by the binary once per
process into a private namespace (it is not imported: two FMUs never share or replace each
other's copy).  Functions only: no C callable is ever handed to Python.  Standard library only.
"""
from __future__ import annotations

import importlib
import os
import sys
import traceback
from typing import Any

#: FMI 2.0 statuses (fmi2Status), as the binary reads them.
WARNING, DISCARD, ERROR, FATAL = 1, 2, 3, 4
#: Variable kinds in the table of :func:`kinds`: 0 is "no variable", then pythonfmu's classes.
KIND_NAMES = ("Real", "Integer", "Boolean", "String")
#: Largest value reference the table covers; past it (or with other keys) the binary lets
#: Python check the references itself.
MAX_REFERENCE = 1 << 20


def load_class(resources: str, module_name: str) -> type:
    """The slave class of ``module_name``: the concrete ``Fmi2Slave`` subclass with the
    longest MRO, on a tie one defined in the module itself (pythonfmu's builder's rule).
    The resources folder goes first on ``sys.path``, once however many instances there are."""
    while resources in sys.path:
        sys.path.remove(resources)
    sys.path.insert(0, resources)
    module = importlib.import_module(module_name)
    found = [value for value in vars(module).values()
             if isinstance(value, type) and not getattr(value, "__abstractmethods__", None)
             and any(c.__name__ == "Fmi2Slave" for c in value.__mro__)]
    if not found:
        raise TypeError(f"no concrete Fmi2Slave subclass in module {module_name!r}")
    return max(found, key=lambda c: (len(c.__mro__), c.__module__ == module.__name__))


def kinds(slave: Any) -> bytes | None:
    """Value reference -> kind code (1 Real, 2 Integer, 3 Boolean, 4 String, 0 none) of the
    slave's ``vars`` table; None when there is no usable table."""
    table = getattr(slave, "vars", None)
    if not isinstance(table, dict) or not table:
        return None
    if not all(type(vr) is int and 0 <= vr < MAX_REFERENCE for vr in table):
        return None
    out = bytearray(max(table) + 1)
    for vr, var in table.items():
        names = {c.__name__ for c in type(var).__mro__}
        out[vr] = next((code for code, name in enumerate(KIND_NAMES, 1) if name in names), 0)
    return bytes(out)


def describe(exc: BaseException) -> tuple[int, str]:
    """(fmi2Status, message) of an exception a slave raised.

    An int attribute ``fmi2_status`` of 2..4 gives that status; otherwise a class (or base
    class) named ``StepRefused`` gives fmi2Discard, anything else fmi2Error.  A raised call
    never completed, so an exception is never a warning: ``fmi2_status`` 1 gives fmi2Error,
    and the message says so (the FMI state must not advance as after a warning)."""
    status = getattr(exc, "fmi2_status", None)
    note = ""
    if type(status) is bool or not isinstance(status, int) or not WARNING <= status <= FATAL:
        refused = any(c.__name__ == "StepRefused" for c in type(exc).__mro__)
        status = DISCARD if refused else ERROR
    elif status == WARNING:
        note = f" [raised with fmi2_status = {status}: a raised call is unfinished, so fmi2Error]"
        status = ERROR
    try:
        detail = str(exc)
    except Exception:  # noqa: BLE001 - a broken __str__ must not hide the exception itself
        detail = "<unprintable>"
    text = type(exc).__name__ + (": " + detail if detail else "") + note
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        last = frames[-1]
        text += f" (at {os.path.basename(last.filename)}:{last.lineno} in {last.name})"
    return int(status), text
