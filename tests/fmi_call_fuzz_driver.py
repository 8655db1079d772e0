"""The subprocess side of tests/test_fmi_call_fuzz.py: random FMI 2.0 call sequences on one FMU.

    python fmi_call_fuzz_driver.py CONFIG.json

CONFIG: {"fmu": path, "examples": n, "seed": s, "log": path, "csv": path of a valid profile}.
hypothesis draws lists of calls; each example starts from one instance (slot 0; a second
slot may be instantiated too) and ends by freeing every instance.  The library is driven
through ctypes directly (raw statuses; NULL components, wrong GUIDs, mistyped and unknown
value references, bad step sizes and times, FMU states and corrupted serialised states).
Every call is appended to the log before it is made, so a crash or a hang names it.

Asserted for every call (``check``):

* the status is fmi2OK, fmi2Warning, fmi2Discard or fmi2Error: never fmi2Fatal (nothing
  in these FMUs makes an instance unusable) nor fmi2Pending;
* fmi2Error comes with at least one logged message of status fmi2Error, whatever loggingOn;
* a call the FMI 2.0 co-simulation state machine does not allow in the instance's state
  (tracked by a model here), an unknown value reference or one of another type gives
  fmi2Error and leaves the state as it was;
* setting an output gives fmi2Error; getters of existing variables give fmi2OK;
* doStep with a step size that is not finite and > 0, a time that is not finite, or a time
  other than the FMU's (backwards or skipping ahead) is never accepted (OK or Warning);
* a corrupted serialised state is refused (fmi2Error);
* after the last example, a fresh instance in the same process runs a normal life cycle
  with fmi2OK throughout (nothing before has poisoned the process).

Prints one JSON line: the number of examples and calls, and the statuses seen per function.
"""
from __future__ import annotations

import ctypes
import faulthandler
import json
import math
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from hypothesis import HealthCheck, given, note, seed, settings
from hypothesis import strategies as st

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
DOCUMENTED = {OK, WARNING, DISCARD, ERROR}

# FMI 2.0 co-simulation states (section 4.2.4), "stepping" = stepComplete or stepFailed:
# after fmi2Discard the binary lets a master step again (fmu_src/native/fmi2_python.c).
INST, INIT, STEP, TERM, ERR = "instantiated", "initializationMode", "stepping", "terminated", "error"
ANY = {INST, INIT, STEP, TERM, ERR}
#: Where each function may be called (FMI 2.0, the table of section 4.2.4).
ALLOWED = {
    "setupExperiment": {INST}, "enterInitializationMode": {INST}, "exitInitializationMode": {INIT},
    "terminate": {STEP}, "reset": ANY, "doStep": {STEP},
    "set": {INST, INIT, STEP}, "get": {INIT, STEP, TERM, ERR},
    "getFMUstate": ANY, "setFMUstate": ANY, "serialize": ANY, "deSerialize": ANY,
    "status": {STEP, TERM},
}
NEXT = {"enterInitializationMode": INIT, "exitInitializationMode": STEP, "terminate": TERM, "reset": INST}

#: Every choice word the FMUs know, and a few they do not.
WORDS = ["quasi-static", "dynamic", "rest", "static", "linear", "end", "sample", "step-end", "hertz",
         "permanent", "wheel", "each", "corrugation", "none", "profile", "loop-solve", "iterate",
         "gauss-seidel", "jacobi", "iqn-ils", "aitken", "fixed-point", "relaxation", "error", "warn"]
JUNK_STRINGS = ["", "glue", "Dynamic", " rest", "ünïcödé", "%s%n%s%%", "x" * 2000, None, b"\xff\xfe\x00"]
REAL_JUNK = [0.0, -0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324, 1e-300]
#: Plausible values of the inputs (start values are 0): force [N], displacement [m].
INPUT_VALUES = {"P": [98.1e3, 2e5, -1e4], "u_rail": [1e-4, -1e-3, 3e-5], "F_ext": [2e4, -5e4]}
INT_JUNK = [0, 1, -1, 2, 50, 2**31 - 1, -2**31]


# -- the library through ctypes -------------------------------------------------------------
class Library:
    def __init__(self, fmu: str) -> None:
        self.md = read_model_description(fmu)
        self.dir = Path(extract(fmu))
        ident = self.md.coSimulation.modelIdentifier
        self.dll = ctypes.CDLL(str(self.dir / "binaries" / "linux64" / f"{ident}.so"))
        self.vars = list(self.md.modelVariables)
        self.by_name = {v.name: v for v in self.vars}
        self.h = float(self.md.defaultExperiment.stepSize)
        self.max_vr = max(v.valueReference for v in self.vars)
        C = c_void_p
        sig = {
            "fmi2Instantiate": (C, [c_char_p, c_int, c_char_p, c_char_p, POINTER(fmi2CallbackFunctions), c_int, c_int]),
            "fmi2FreeInstance": (None, [C]),
            "fmi2SetDebugLogging": (c_int, [C, c_int, c_size_t, POINTER(c_char_p)]),
            "fmi2SetupExperiment": (c_int, [C, c_int, c_double, c_double, c_int, c_double]),
            "fmi2EnterInitializationMode": (c_int, [C]), "fmi2ExitInitializationMode": (c_int, [C]),
            "fmi2Terminate": (c_int, [C]), "fmi2Reset": (c_int, [C]), "fmi2CancelStep": (c_int, [C]),
            "fmi2DoStep": (c_int, [C, c_double, c_double, c_int]),
            "fmi2GetStatus": (c_int, [C, c_int, POINTER(c_int)]),
            "fmi2GetRealStatus": (c_int, [C, c_int, POINTER(c_double)]),
            "fmi2GetIntegerStatus": (c_int, [C, c_int, POINTER(c_int)]),
            "fmi2GetBooleanStatus": (c_int, [C, c_int, POINTER(c_int)]),
            "fmi2GetStringStatus": (c_int, [C, c_int, POINTER(c_char_p)]),
            "fmi2GetFMUstate": (c_int, [C, POINTER(c_void_p)]), "fmi2SetFMUstate": (c_int, [C, c_void_p]),
            "fmi2FreeFMUstate": (c_int, [C, POINTER(c_void_p)]),
            "fmi2SerializedFMUstateSize": (c_int, [C, c_void_p, POINTER(c_size_t)]),
            "fmi2SerializeFMUstate": (c_int, [C, c_void_p, c_char_p, c_size_t]),
            "fmi2DeSerializeFMUstate": (c_int, [C, c_char_p, c_size_t, POINTER(c_void_p)]),
            "fmi2GetDirectionalDerivative": (c_int, [C, POINTER(c_uint), c_size_t, POINTER(c_uint), c_size_t,
                                                     POINTER(c_double), POINTER(c_double)]),
            "fmi2SetRealInputDerivatives": (c_int, [C, POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)]),
            "fmi2GetRealOutputDerivatives": (c_int, [C, POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)]),
        }
        for kind, ctype in (("Real", c_double), ("Integer", c_int), ("Boolean", c_int), ("String", c_char_p)):
            sig[f"fmi2Get{kind}"] = (c_int, [C, POINTER(c_uint), c_size_t, POINTER(ctype)])
            sig[f"fmi2Set{kind}"] = (c_int, [C, POINTER(c_uint), c_size_t, POINTER(ctype)])
        for name, (restype, argtypes) in sig.items():
            f = getattr(self.dll, name)
            f.restype, f.argtypes = restype, argtypes
        self.messages: list[tuple[int, str]] = []  # of the current call

        def logger(env, instance, status, category, message):  # noqa: ANN001
            self.messages.append((status, (message or b"").decode("utf-8", "replace")))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._keep = logger

    def resources(self, form: str) -> bytes:
        path = str(self.dir / "resources")
        uri = {"file:///": Path(path).as_uri(), "localhost": "file://localhost" + path, "plain": path}[form]
        return uri.encode()


CTYPE = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}


class Slot:
    """One instance and the model of its FMI state."""

    def __init__(self) -> None:
        self.c: int | None = None
        self.mode = INST
        self.t: float | None = None  # the slave's time (setupExperiment, exitInit, steps)
        self.states: list[list] = []  # [pointer, mode, t]
        self.logging = True
        self.categories: list[str] | None = None


class Harness:
    def __init__(self, lib: Library, log, csv: str) -> None:  # noqa: ANN001
        self.lib, self.log, self.csv = lib, log, csv
        self.slots = [Slot(), Slot()]
        self.blobs: list[tuple[bytes, str, float | None]] = []  # serialised states: bytes, mode, t
        self.calls = 0
        self.seen: dict[str, dict[int, int]] = {}
        self.trace: list | None = None  # [function, status, messages] of every call, when replaying

    # -- calling and checking -------------------------------------------------------------
    def call(self, name: str, *args):  # noqa: ANN002
        self.log.write(f"  {name}{tuple(_show(a) for a in args)}\n")
        self.log.flush()
        self.lib.messages.clear()
        result = getattr(self.lib.dll, name)(*args)
        self.calls += 1
        self.log.write(f"    -> {result if isinstance(result, int) or result is None else 'instance'}"
                       f" {[m[:120] for _, m in self.lib.messages[-2:]]}\n")
        if self.trace is not None:
            self.trace.append([name, result, [m for _, m in self.lib.messages]])
        return result

    def check(self, name: str, status: int, slot: Slot | None, expect: set[int] | None = None) -> int:
        """The properties every status has (module docstring); ``slot`` None: a NULL component
        (no instance to log through)."""
        counts = self.seen.setdefault(name, {})
        counts[status] = counts.get(status, 0) + 1
        assert status in DOCUMENTED, f"{name} returned {status} (messages {self.lib.messages})"
        if status == ERROR and slot is not None:
            assert any(s == ERROR for s, _ in self.lib.messages), f"{name}: fmi2Error without an error message"
        if expect is not None:
            assert status in expect, f"{name} returned {status}, expected {sorted(expect)} " \
                                     f"(state {slot.mode if slot else None}; messages {self.lib.messages})"
        return status

    def run_op(self, op: tuple) -> None:
        kind, index = op[0], op[1]
        slot = self.slots[index]
        getattr(self, "op_" + kind)(slot, *op[2:])

    # -- life cycle --------------------------------------------------------------------------
    def op_instantiate(self, slot: Slot, guid: str, cosim: bool, logging: bool, form: str) -> None:
        if slot.c is not None:
            self.op_free(slot, True)
        md = self.lib.md
        g = {"right": md.guid.encode(), "wrong": b"{00000000-0000-0000-0000-000000000000}", "null": None}[guid]
        c = self.call("fmi2Instantiate", b"fuzz", 1 if cosim else 0, g, self.lib.resources(form),
                      byref(self.lib.callbacks), 0, 1 if logging else 0)
        if guid == "right" and cosim:
            assert c, f"fmi2Instantiate failed: {self.lib.messages}"
        else:
            assert not c, "fmi2Instantiate accepted a wrong GUID or model exchange"
            assert any(s == ERROR for s, _ in self.lib.messages), "a refused fmi2Instantiate without a message"
        slot.__init__()
        slot.c, slot.logging = c or None, logging

    def op_free(self, slot: Slot, free_states: bool) -> None:
        if slot.c is None:
            self.call("fmi2FreeInstance", None)
            return
        if free_states:
            for state in slot.states:
                ptr = c_void_p(state[0])
                self.check("fmi2FreeFMUstate", self.call("fmi2FreeFMUstate", slot.c, byref(ptr)), slot, {OK})
        self.call("fmi2FreeInstance", slot.c)
        slot.__init__()

    def _simple(self, slot: Slot, function: str, name: str, *args) -> int:  # noqa: ANN002
        """A call whose permission the state table gives; the state follows its status."""
        if slot.c is None:
            return self.check(name, self.call(name, None, *args), None, {ERROR})
        allowed = slot.mode in ALLOWED[function]
        status = self.check(name, self.call(name, slot.c, *args), slot, None if allowed else {ERROR})
        if allowed:
            if status <= WARNING and function in NEXT:
                slot.mode = NEXT[function]
            elif status == ERROR:
                slot.mode = ERR
        return status

    def op_setup(self, slot: Slot, tol: bool, start: float, stop_defined: bool, stop: float) -> None:
        if self._simple(slot, "setupExperiment", "fmi2SetupExperiment", int(tol), 1e-6, start, int(stop_defined),
                        stop) <= WARNING:
            slot.t = start

    def op_enter(self, slot: Slot) -> None:
        self._simple(slot, "enterInitializationMode", "fmi2EnterInitializationMode")

    def op_exit(self, slot: Slot) -> None:
        if self._simple(slot, "exitInitializationMode", "fmi2ExitInitializationMode") <= WARNING and slot.t is None:
            slot.t = 0.0

    def op_terminate(self, slot: Slot) -> None:
        self._simple(slot, "terminate", "fmi2Terminate")

    def op_reset(self, slot: Slot) -> None:
        if self._simple(slot, "reset", "fmi2Reset") <= WARNING:
            slot.t = None

    def op_debug(self, slot: Slot, on: bool, categories: list[str] | None) -> None:
        array = (c_char_p * max(1, len(categories or [])))(*[c.encode() for c in categories or []])
        n = len(categories or [])
        status = self.call("fmi2SetDebugLogging", slot.c, int(on), n, array if categories is not None else None)
        self.check("fmi2SetDebugLogging", status, slot if slot.c else None, {OK} if slot.c else {ERROR})
        if slot.c:
            slot.logging, slot.categories = on, categories or None

    def op_unsupported(self, slot: Slot, which: str) -> None:
        vr, order, value = (c_uint * 1)(0), (c_int * 1)(1), (c_double * 1)(0.0)
        if which == "cancel":
            status = self.call("fmi2CancelStep", slot.c)
        elif which == "directional":
            status = self.call("fmi2GetDirectionalDerivative", slot.c, vr, 1, vr, 1, value, (c_double * 1)())
        else:
            status = self.call(which, slot.c, vr, 1, order, value)
        self.check(which, status, slot if slot.c else None, {ERROR})

    # -- values ------------------------------------------------------------------------------
    def _refs(self, picks: list) -> list[int]:
        out = []
        for p in picks:  # a position in the variable list, a variable's name, or a reference that is none
            if isinstance(p, str) and p in self.lib.by_name:
                out.append(self.lib.by_name[p].valueReference)
            elif isinstance(p, str):
                out.append({"above": self.lib.max_vr + 1, "big": 2**31, "max": 2**32 - 1}[p])
            else:
                out.append(self.lib.vars[p % len(self.lib.vars)].valueReference)
        return out

    def _refs_ok(self, kind: str, refs: list[int]) -> bool:
        known = {v.valueReference: v.type for v in self.lib.vars}
        return all(known.get(r) == kind for r in refs)

    def _value(self, kind: str, vr: int, pick) -> object:  # noqa: ANN001
        var = next((v for v in self.lib.vars if v.valueReference == vr), None)
        if kind == "Real":
            if isinstance(pick, float):
                return pick
            if pick == "start":
                return float(var.start) if var is not None and var.start and var.type == "Real" else 0.0
            base = var.name.partition("[")[0] if var is not None else ""
            if pick.startswith("input") and base in INPUT_VALUES:
                return INPUT_VALUES[base][int(pick[5:]) % len(INPUT_VALUES[base])]
            scale = {"half": 0.5, "double": 2.0}.get(pick, 1.0)
            start = float(var.start) if var is not None and var.type == "Real" and var.start else 0.0
            return start * scale
        if kind in ("Integer", "Boolean"):
            if pick == "start" and var is not None and var.start is not None and var.type == kind:
                return int(var.start) if kind == "Integer" else int(var.start in ("true", "1"))
            return pick if isinstance(pick, int) else 0
        if isinstance(pick, (tuple, list)):  # ("choice", i): a word the variable's description names
            names = [w for w in WORDS if f'"{w}"' in (var.description or "")] if var is not None else []
            return names[pick[1] % len(names)].encode() if names else b""
        if pick == "csv":
            return self.csv.encode()
        if pick == "binary":
            binary = f"{self.lib.md.coSimulation.modelIdentifier}.so"
            return str(self.lib.dir / "binaries" / "linux64" / binary).encode()
        if pick == "folder":
            return str(self.lib.dir).encode()
        if pick == "start":
            return (var.start or "").encode() if var is not None and var.type == "String" else b""
        return pick.encode() if isinstance(pick, str) else pick

    def op_set(self, slot: Slot, kind: str, entries: list) -> None:
        refs = self._refs([p for p, _ in entries])
        values = [self._value(kind, r, v) for r, (_, v) in zip(refs, entries)]
        name = f"fmi2Set{kind}"
        array = (CTYPE[kind] * max(1, len(values)))(*values)
        vrs = (c_uint * max(1, len(refs)))(*refs)
        if slot.c is None:
            self.check(name, self.call(name, None, vrs, len(refs), array), None, {ERROR})
            return
        allowed = slot.mode in ALLOWED["set"]
        valid = self._refs_ok(kind, refs)
        outputs = {v.valueReference for v in self.lib.vars if v.causality == "output"}
        expect = None
        if not (allowed and valid):
            expect = {ERROR}
        elif any(r in outputs for r in refs):
            expect = {ERROR}  # setting an output
        status = self.check(name, self.call(name, slot.c, vrs, len(refs), array), slot, expect)
        if allowed and valid and refs and status == ERROR:
            slot.mode = ERR

    def op_get(self, slot: Slot, kind: str, picks: list) -> None:
        refs = self._refs(picks)
        name = f"fmi2Get{kind}"
        array = (CTYPE[kind] * max(1, len(refs)))()
        vrs = (c_uint * max(1, len(refs)))(*refs)
        if slot.c is None:
            self.check(name, self.call(name, None, vrs, len(refs), array), None, {ERROR})
            return
        allowed = slot.mode in ALLOWED["get"]
        valid = self._refs_ok(kind, refs)
        expect = {OK} if allowed and valid else {ERROR}
        status = self.check(name, self.call(name, slot.c, vrs, len(refs), array), slot, expect)
        if status == OK:
            values = [array[i] for i in range(len(refs))]  # (strings: readable until the next call)
            if self.trace is not None:
                self.trace[-1].append([v.decode("utf-8", "replace") if isinstance(v, bytes) else v for v in values])

    def op_status(self, slot: Slot, which: str, kind: int) -> None:
        name = f"fmi2Get{which}Status"
        value = {"": c_int, "Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}[which]()
        status = self.call(name, slot.c, kind, byref(value))
        if slot.c is None or slot.mode not in ALLOWED["status"]:
            self.check(name, status, slot if slot.c else None, {ERROR})
            return
        available = {"": 0, "Real": 2, "Boolean": 3}.get(which)
        self.check(name, status, slot, {OK} if kind == available else {DISCARD})

    # -- stepping ----------------------------------------------------------------------------
    def op_step(self, slot: Slot, t_pick: str, h_pick: str, no_set_prior: bool) -> None:
        h0 = self.lib.h
        h = {"h": h0, "third": h0 / 3, "2.5h": 2.5 * h0, "10h": 10 * h0, "zero": 0.0, "negative": -h0,
             "nan": math.nan, "inf": math.inf, "-inf": -math.inf, "huge": 1e300, "tiny": 1e-300,
             "denormal": 5e-324}[h_pick]
        now = slot.t if slot.t is not None else 0.0
        t = {"now": now, "ahead": now + h0, "behind": now - h0, "nan": math.nan, "inf": math.inf,
             "round-off": now * (1 + 1e-13)}[t_pick]
        if slot.c is None:
            self.check("fmi2DoStep", self.call("fmi2DoStep", None, t, h, int(no_set_prior)), None, {ERROR})
            return
        allowed = slot.mode == STEP
        # the slave's time check has the slack of fmu_src/component_slave.py (_TIME_RTOL, _TIME_ATOL)
        bad = not (math.isfinite(h) and h > 0) or not math.isfinite(t) \
            or not math.isclose(t, now, rel_tol=1e-9, abs_tol=1e-12)
        expect = {ERROR} if not allowed else {DISCARD, ERROR} if bad else None
        status = self.check("fmi2DoStep", self.call("fmi2DoStep", slot.c, t, h, int(no_set_prior)), slot, expect)
        if allowed:
            if status <= WARNING:
                slot.t = t + h
            elif status == ERROR:
                slot.mode = ERR

    # -- FMU states --------------------------------------------------------------------------
    def op_get_state(self, slot: Slot, overwrite: int | None) -> None:
        if slot.c is None:
            ptr = c_void_p()
            self.check("fmi2GetFMUstate", self.call("fmi2GetFMUstate", None, byref(ptr)), None, {ERROR})
            return
        target = slot.states[overwrite % len(slot.states)] if overwrite is not None and slot.states else None
        ptr = c_void_p(target[0] if target else None)
        status = self.check("fmi2GetFMUstate", self.call("fmi2GetFMUstate", slot.c, byref(ptr)), slot)
        if status <= WARNING:
            if target:
                assert ptr.value == target[0], "fmi2GetFMUstate did not overwrite the state given"
                target[1:] = [slot.mode, slot.t]
            else:
                slot.states.append([ptr.value, slot.mode, slot.t])
        elif status == ERROR:
            slot.mode = ERR

    def op_set_state(self, slot: Slot, index: int) -> None:
        if slot.c is None or not slot.states:
            return
        state = slot.states[index % len(slot.states)]
        status = self.check("fmi2SetFMUstate", self.call("fmi2SetFMUstate", slot.c, state[0]), slot)
        if status <= WARNING:
            if state[1] is not None:
                slot.mode = state[1]
            elif slot.mode == ERR:
                slot.mode = STEP
            slot.t = state[2]
        elif status == ERROR:
            slot.mode = ERR

    def op_free_state(self, slot: Slot, index: int) -> None:
        if slot.c is None or not slot.states:
            return
        state = slot.states.pop(index % len(slot.states))
        ptr = c_void_p(state[0])
        self.check("fmi2FreeFMUstate", self.call("fmi2FreeFMUstate", slot.c, byref(ptr)), slot, {OK})
        assert ptr.value is None, "fmi2FreeFMUstate left the pointer set"

    def op_serialize(self, slot: Slot, index: int) -> None:
        if slot.c is None or not slot.states:
            return
        state = slot.states[index % len(slot.states)]
        size = c_size_t()
        status = self.check("fmi2SerializedFMUstateSize",
                            self.call("fmi2SerializedFMUstateSize", slot.c, state[0], byref(size)), slot)
        if status == ERROR:
            slot.mode = ERR
        if status > WARNING:
            return
        buffer = ctypes.create_string_buffer(size.value)
        status = self.check("fmi2SerializeFMUstate",
                            self.call("fmi2SerializeFMUstate", slot.c, state[0], buffer, size.value), slot, {OK})
        self.blobs.append((buffer.raw, state[1], state[2]))

    def op_deserialize(self, slot: Slot, index: int, damage: str) -> None:
        if slot.c is None or not self.blobs:
            return
        blob, mode, t = self.blobs[index % len(self.blobs)]
        data = {"none": blob, "no-trailer": blob[:-24], "truncated": blob[: len(blob) // 2], "empty": b"",
                "garbage": b"\x80\x05\xff" + bytes(range(64))}[damage]
        ptr = c_void_p()
        allowed = slot.mode in ALLOWED["deSerialize"]
        expect = {ERROR} if damage in ("truncated", "empty", "garbage") or not allowed else None
        status = self.check("fmi2DeSerializeFMUstate",
                            self.call("fmi2DeSerializeFMUstate", slot.c, data, len(data), byref(ptr)), slot, expect)
        if status <= WARNING:
            slot.states.append([ptr.value, mode if damage == "none" else None, t])
        elif allowed and status == ERROR:
            slot.mode = ERR

    # -- end of an example -------------------------------------------------------------------
    def start(self, logging: bool, where: str) -> None:
        """Slot 0 instantiated, and brought to ``where`` by calls in the right order."""
        slot = self.slots[0]
        self.op_instantiate(slot, "right", True, logging, "file:///")
        if where == "instantiated":
            return
        self.op_setup(slot, False, 0.0, False, 0.0)
        self.op_enter(slot)
        if where == "initializationMode":
            return
        self.op_exit(slot)
        if where == "stepped":
            inputs = [v for v in self.lib.vars if v.causality == "input"]
            self.op_set(slot, "Real", [(self.lib.vars.index(v), "input0") for v in inputs])
            for _ in range(3):
                self.op_step(slot, "now", "h", False)

    def finish(self, free_states: bool) -> None:
        for slot in self.slots:
            if slot.c is not None:
                self.op_free(slot, free_states)

    def sanity(self) -> None:
        """A normal life cycle in a fresh instance: fmi2OK throughout."""
        slot = Slot()
        self.log.write("sanity life cycle\n")
        self.slots[0] = slot
        self.op_instantiate(slot, "right", True, True, "file:///")
        for function, name, args in (("setupExperiment", "fmi2SetupExperiment", (0, 0.0, 0.0, 0, 0.0)),
                                     ("enterInitializationMode", "fmi2EnterInitializationMode", ()),
                                     ("exitInitializationMode", "fmi2ExitInitializationMode", ())):
            assert self.check(name, self.call(name, slot.c, *args), slot) == OK, self.lib.messages
        inputs = [v for v in self.lib.vars if v.causality == "input"]
        base = inputs[0].name.partition("[")[0]
        vrs = (c_uint * len(inputs))(*[v.valueReference for v in inputs])
        values = (c_double * len(inputs))(*[INPUT_VALUES[base][0]] * len(inputs))
        outputs = [v.valueReference for v in self.lib.vars if v.causality == "output" and v.type == "Real"]
        out = (c_double * len(outputs))()
        for k in range(3):
            assert self.call("fmi2SetReal", slot.c, vrs, len(inputs), values) == OK, self.lib.messages
            assert self.call("fmi2DoStep", slot.c, k * self.lib.h, self.lib.h, 1) == OK, self.lib.messages
            assert self.call("fmi2GetReal", slot.c, (c_uint * len(outputs))(*outputs), len(outputs), out) == OK
            assert all(math.isfinite(y) for y in out), list(out)
        assert self.call("fmi2Terminate", slot.c) == OK, self.lib.messages
        self.call("fmi2FreeInstance", slot.c)


def _show(a):  # noqa: ANN001
    """A ctypes argument, short, for the log."""
    if isinstance(a, (int, float, str, type(None))):
        return a
    if isinstance(a, bytes):
        return a[:60]
    if isinstance(a, ctypes.Array):
        return [_show(x) for x in list(a)[:4]]
    return type(a).__name__


# -- the call sequences ------------------------------------------------------------------------
# hypothesis's own choice of values within a large one_of repeats a few values per example
# (measured: among 130 doSteps of 200 examples, no huge, infinite or negative step size), so
# an example is drawn with a Random that hypothesis controls (st.randoms: seeded, replayed and
# shrunk by hypothesis), with the weights below.
STEP_TIMES = ["now"] * 6 + ["ahead", "behind", "nan", "inf", "round-off"]
STEP_SIZES = ["h"] * 8 + ["third", "2.5h", "10h", "zero", "negative", "nan", "inf", "-inf", "huge", "tiny",
                          "denormal"]
#: operation -> weight
WEIGHTS = {"instantiate": 3, "free": 2, "setup": 3, "enter": 4, "exit": 4, "terminate": 2, "reset": 3, "set": 12,
           "get": 5, "step": 14, "get_state": 4, "set_state": 3, "free_state": 2, "serialize": 3, "deserialize": 3,
           "status": 2, "debug": 2, "unsupported": 2}
STARTS = ["instantiated", "initializationMode", "stepping", "stepping", "stepped", "stepped"]


def draw_example(lib: Library, r) -> tuple:  # noqa: ANN001
    """(loggingOn, free states before instances, where slot 0 starts, [operation...])."""
    n = len(lib.vars)
    kinds = ["Real", "Real", "Real", "Integer", "Boolean", "String", "String"]
    inputs = [i for i, v in enumerate(lib.vars) if v.causality == "input"]

    def slot() -> int:
        return r.choice([0, 0, 0, 1])

    def vr_pick():  # noqa: ANN202
        return r.randrange(n) if r.random() < 0.8 else r.choice(["above", "big", "max"])

    def value(kind: str):  # noqa: ANN202
        u = r.random()
        if kind == "Real":
            if u < 0.5:
                return r.choice(["start", "start", "half", "double", "input0", "input1", "input2"])
            return r.choice(REAL_JUNK) if u < 0.8 else r.choice([r.uniform(-1e6, 1e6), 10 ** r.uniform(-320, 308)])
        if kind == "Integer":
            return "start" if u < 0.4 else r.choice(INT_JUNK) if u < 0.8 else r.randint(-2**31, 2**31 - 1)
        if kind == "Boolean":
            return r.choice(["start", 0, 1, 2, -1])
        if u < 0.25:
            return "start"
        if u < 0.6:
            return ("choice", r.randrange(4))
        return r.choice(WORDS + JUNK_STRINGS + ["csv", "binary", "folder", "/no/such/profile.csv"])

    def op() -> tuple:
        kind = r.choices(list(WEIGHTS), weights=list(WEIGHTS.values()))[0]
        s = slot()
        if kind == "instantiate":
            return (kind, s, r.choice(["right"] * 3 + ["wrong", "null"]), r.random() < 0.8, r.random() < 0.5,
                    r.choice(["file:///", "localhost", "plain"]))
        if kind == "free":
            return (kind, s, r.random() < 0.5)
        if kind == "setup":
            return (kind, s, r.random() < 0.5, r.choice([0.0, 0.0, 0.0, 0.25, -1.0, math.nan]), r.random() < 0.5,
                    r.choice([0.6, -1.0, math.nan]))
        if kind in ("enter", "exit", "terminate", "reset"):
            return (kind, s)
        if kind == "set":  # an input 40 % of the time (1 to 3 of 20 to 50 variables)
            first = r.choice(inputs) if r.random() < 0.4 else r.randrange(n)
            k = lib.vars[first].type if r.random() < 0.8 else r.choice(kinds)
            picks = ([first] if r.random() < 0.85 else []) + [vr_pick() for _ in range(r.choice([0, 0, 1, 2]))]
            return (kind, s, k, [(p, value(k)) for p in picks])
        if kind == "get":
            picks = [vr_pick() for _ in range(r.randint(0, 4))]
            typed = picks and isinstance(picks[0], int) and r.random() < 0.7
            return (kind, s, lib.vars[picks[0]].type if typed else r.choice(kinds), picks)
        if kind == "step":
            return (kind, s, r.choice(STEP_TIMES), r.choice(STEP_SIZES), r.random() < 0.3)
        if kind == "get_state":
            return (kind, s, None if r.random() < 0.7 else r.randrange(4))
        if kind in ("set_state", "free_state", "serialize"):
            return (kind, s, r.randrange(4))
        if kind == "deserialize":
            return (kind, s, r.randrange(4), r.choice(["none"] * 3 + ["no-trailer", "truncated", "empty", "garbage"]))
        if kind == "status":
            return (kind, s, r.choice(["", "Real", "Integer", "Boolean", "String"]), r.choice([0, 1, 2, 3, 99]))
        if kind == "debug":
            return (kind, s, r.random() < 0.7,
                    r.choice([None, [], ["logStatusError"], ["logAll"], ["no-such-category"]]))
        return (kind, s, r.choice(["cancel", "directional", "fmi2SetRealInputDerivatives",
                                   "fmi2GetRealOutputDerivatives"]))

    return (r.random() < 0.7, r.random() < 0.8, r.choice(STARTS), [op() for _ in range(r.randint(4, 40))])


def replay(harness: Harness, config: dict) -> int:
    """The operations config["replay"] from config["start"], checked as in the fuzz; prints
    the trace: [function, status (or the instance pointer), messages] of every call after the start."""
    faulthandler.dump_traceback_later(float(config.get("example_timeout", 120.0)), exit=True)
    harness.start(config.get("logging", True), config.get("start", "stepping"))
    harness.trace = []
    for op in config["replay"]:
        harness.log.write(f"{op!r}\n")
        harness.run_op(op)
    trace, harness.trace = harness.trace, None
    harness.finish(True)
    print(json.dumps({"trace": trace}), flush=True)
    return 0


def main(config_path: str) -> int:
    config = json.loads(Path(config_path).read_text())
    faulthandler.enable()
    lib = Library(config["fmu"])
    log = open(config["log"], "w", buffering=1)  # noqa: SIM115
    harness = Harness(lib, log, config["csv"])
    if "replay" in config:
        return replay(harness, config)
    examples = [0]
    per_example = float(config.get("example_timeout", 120.0))

    @seed(config["seed"])
    @settings(max_examples=config["examples"], deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck), print_blob=False)
    @given(st.randoms(use_true_random=config.get("true_random", True)))
    def fuzz(r) -> None:  # noqa: ANN001
        logging, free_states, where, ops = draw_example(lib, r)
        note(f"loggingOn={logging} free_states={free_states} start={where} operations={ops!r}")
        examples[0] += 1
        faulthandler.dump_traceback_later(per_example, exit=True)  # a hang: where, then exit 1
        log.write(f"example {examples[0]}: logging={logging} free_states={free_states} start={where}\n")
        harness.slots = [Slot(), Slot()]
        harness.blobs = []
        try:
            harness.start(logging, where)
            for op in ops:
                log.write(f"{op!r}\n")
                harness.run_op(op)
        finally:
            harness.finish(free_states)
            faulthandler.cancel_dump_traceback_later()

    fuzz()
    harness.sanity()
    log.write("done\n")
    print(json.dumps({"examples": examples[0], "calls": harness.calls, "statuses": harness.seen}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
