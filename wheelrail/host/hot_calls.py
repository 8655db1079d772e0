"""The FMU backend's hot FMI calls, the ones a master makes at every communication point: set
the inputs, doStep, get the outputs.

Through ctypes, each argument of a call costs: a bare prototype (:func:`bare_call`) spends
about 0.15 us converting each one, so fmi3DoStep's eight arguments cost twice fmi2DoStep's four.
Here each call's arguments sit in a block made once (the instance, the value references, the
array of values, their numbers; doStep's t and h, set before each call, and fmi3DoStep's
out-arguments), and ``native/fmi_calls.c`` makes the FMU's call from it: Python passes one
pointer, and a call costs about the same whatever its FMI version (bench/bench_fmi3.py).  The
library is compiled on first use and kept in the cache
(:func:`fmu_src.standalone_compile.cached_library`).  Without a C compiler, or if the build
fails, the calls are bare prototypes over the same blocks: the same FMU calls with the same
arguments, only slower (logged once).
"""
from __future__ import annotations

import functools
import logging
from ctypes import (
    CDLL, CFUNCTYPE, Array, Structure, addressof, byref, c_bool, c_double, c_int, c_size_t, c_void_p, cast,
)
from pathlib import Path
from typing import Any, Callable

from fmu_src.native.compile import NativeUnavailable
from fmu_src.standalone_compile import cached_library

log = logging.getLogger(__name__)

SOURCE_DIR = Path(__file__).parent / "native"

#: The set and get functions and their trampolines in native/fmi_calls.c.
_ARRAY_CALLS = {"fmi2SetReal": "wr_set2", "fmi2GetReal": "wr_get2",
                "fmi3SetFloat64": "wr_set3", "fmi3GetFloat64": "wr_get3"}


class _ArrayBlock(Structure):
    """fmi_calls.c's WrArrayCall."""

    _fields_ = [("fn", c_void_p), ("instance", c_void_p), ("vr", c_void_p), ("n_vr", c_size_t),
                ("values", c_void_p), ("n_values", c_size_t)]


class StepBlock(Structure):
    """fmi_calls.c's WrStepCall: doStep's arguments (set ``t`` and ``h`` before each call) and,
    after an fmi3DoStep, its out-arguments (``terminate``: terminateSimulation)."""

    _fields_ = [("fn", c_void_p), ("instance", c_void_p), ("t", c_double), ("h", c_double),
                ("no_set_prior", c_int), ("event_handling_needed", c_bool), ("terminate", c_bool),
                ("early_return", c_bool), ("last_successful_time", c_double)]


def bare_call(fmu: Any, name: str, *argtypes: Any) -> Callable[..., int]:
    """The FMU's exported function ``name`` (from fmpy's loaded library ``fmu.dll``) as a bare
    ctypes prototype returning the status: ``argtypes`` take c_void_p for the instance and every
    pointer, passed as integer addresses of arrays made once.  It skips fmpy's per-call Python
    wrapper (0.6 of the time per call); the caller checks the status."""
    return CFUNCTYPE(c_int, *argtypes)(_address(fmu.dll, name))


def _address(library: CDLL, name: str) -> int:
    """The address of the exported function ``name`` of ``library``."""
    return cast(getattr(library, name), c_void_p).value


def _instance(fmu: Any) -> int:
    component = fmu.component
    return getattr(component, "value", component)


@functools.cache
def _library() -> CDLL | None:
    try:
        return CDLL(str(cached_library(SOURCE_DIR, "fmi_calls")))
    except (NativeUnavailable, RuntimeError, OSError) as exc:
        log.info("FMI host: the compiled hot calls are unavailable (%s); calling through ctypes prototypes", exc)
        return None


def _trampoline(lib: CDLL, name: str, block: Structure) -> Callable[[], int]:
    """native/fmi_calls.c's ``name`` bound to ``block`` (an untyped call: ctypes passes the
    pointer as it is; byref keeps the block alive)."""
    return functools.partial(CFUNCTYPE(c_int)(_address(lib, name)), byref(block))


def array_call(fmu: Any, name: str, vr: Array, values: Array, n_values: int) -> Callable[[], int]:
    """``name`` (fmi2SetReal, fmi2GetReal, fmi3SetFloat64 or fmi3GetFloat64) of the value
    references ``vr`` with the array ``values`` (``n_values`` of them; FMI 3.0 counts array
    elements) as a call without arguments that returns the status; fill ``values`` before a
    set, read them after a get.  The call keeps ``vr`` and ``values`` alive."""
    block = _ArrayBlock(_address(fmu.dll, name), _instance(fmu), addressof(vr), len(vr), addressof(values), n_values)
    lib = _library()
    if lib is not None:
        call = _trampoline(lib, _ARRAY_CALLS[name], block)
    else:
        fmi3 = name.startswith("fmi3")
        bare = bare_call(fmu, name, c_void_p, c_void_p, c_size_t, c_void_p, *((c_size_t,) if fmi3 else ()))
        call = functools.partial(bare, block.instance, block.vr, block.n_vr, block.values,
                                 *((block.n_values,) if fmi3 else ()))
    call.keep = (block, vr, values)  # the block holds their addresses: they live as long as the call
    return call


def step_call(fmu: Any, fmi3: bool) -> tuple[StepBlock, Callable[[], int]]:
    """doStep as a call without arguments that returns the status, and its block: set
    ``block.t`` and ``block.h`` before each call; noSetFMUStatePriorToCurrentPoint is true (a
    rollback restores the state at the step's start, never earlier)."""
    name = "fmi3DoStep" if fmi3 else "fmi2DoStep"
    block = StepBlock(_address(fmu.dll, name), _instance(fmu), 0.0, 0.0, 1)
    lib = _library()
    if lib is not None:
        return block, _trampoline(lib, "wr_step3" if fmi3 else "wr_step2", block)
    if not fmi3:
        bare2 = bare_call(fmu, name, c_void_p, c_double, c_double, c_int)
        return block, lambda: bare2(block.instance, block.t, block.h, block.no_set_prior)
    bare3 = bare_call(fmu, name, c_void_p, c_double, c_double, c_bool, *[c_void_p] * 4)
    at = addressof(block)
    flags = tuple(at + getattr(StepBlock, f).offset
                  for f in ("event_handling_needed", "terminate", "early_return", "last_successful_time"))
    return block, lambda: bare3(block.instance, block.t, block.h, bool(block.no_set_prior), *flags)


def compiled() -> bool:
    """Whether the calls go through the compiled library (else bare prototypes)."""
    return _library() is not None
