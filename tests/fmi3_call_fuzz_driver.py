"""The subprocess side of tests/test_standalone_fmi3_fuzz.py: random FMI 3.0 call sequences on
one standalone FMI 3.0 FMU (the FMI 2.0 fuzzer, tests/fmi_call_fuzz_driver.py, in FMI 3 terms).

    python fmi3_call_fuzz_driver.py CONFIG.json

CONFIG: {"fmu": path, "examples": n, "seed": s, "log": path}.  hypothesis draws (through a
Random it controls) lists of calls on one instance and a second one; the library is driven
through ctypes (raw statuses; NULL instances, wrong tokens, unknown and mistyped value
references, nValues that do not match the arrays, bad step sizes and times, n_contacts set to
other values, FMU states and corrupted serialised states).  Each call is logged before it is made.
Asserted for every call: the status is fmi3OK, fmi3Warning, fmi3Discard or fmi3Error (never
fmi3Fatal); fmi3Error comes with a logged error message; a call the FMI 3.0 co-simulation state
machine (without event mode) does not allow now, an unknown or mistyped reference or a wrong
nValues gives fmi3Error and leaves the state as it was; fmi3DoStep's lastSuccessfulTime is the
FMU's time after the call; a bad step size or time is never accepted; a corrupted serialised
state is refused.  After the last example a fresh instance runs a normal life cycle with fmi3OK
throughout.  Prints one JSON line: examples, calls and the statuses seen per function.
"""
from __future__ import annotations

import ctypes
import faulthandler
import json
import math
import sys
from ctypes import CFUNCTYPE, POINTER, byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint32, c_uint64
from ctypes import c_void_p
from pathlib import Path

from fmpy import extract, read_model_description
from hypothesis import HealthCheck, given, note, seed, settings
from hypothesis import strategies as st

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
INST, CONF, INIT, STEP, TERM, ERR = "instantiated", "configuration", "initialization", "step", "terminated", "error"
ANY = {INST, CONF, INIT, STEP, TERM, ERR}
ALLOWED = {"fmi3EnterConfigurationMode": {INST}, "fmi3ExitConfigurationMode": {CONF},
           "fmi3EnterInitializationMode": {INST}, "fmi3ExitInitializationMode": {INIT}, "fmi3Terminate": {STEP},
           "fmi3Reset": ANY, "fmi3DoStep": {STEP}, "set": {INST, INIT, STEP}, "get": {INIT, STEP, TERM, ERR}}
NEXT = {"fmi3EnterConfigurationMode": CONF, "fmi3ExitConfigurationMode": INST, "fmi3EnterInitializationMode": INIT,
        "fmi3ExitInitializationMode": STEP, "fmi3Terminate": TERM, "fmi3Reset": INST}
LOG = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
CTYPE = {"Float64": c_double, "Int32": c_int, "Boolean": c_bool, "String": c_char_p, "UInt64": c_uint64}
REAL_JUNK = [0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e300, 5e-324, 98.1e3, 1e-4, -1e-3]
WORDS = [b"sample", b"step-end", b"hertz", b"linear", b"rest", b"static", b"", b"junk", None, b"\xff\xfe"]
STEP_TIMES = ["now"] * 6 + ["ahead", "behind", "nan", "inf"]
STEP_SIZES = ["h"] * 8 + ["2.5h", "zero", "negative", "nan", "inf", "huge", "tiny"]
UNSUPPORTED = ["fmi3EnterEventMode", "fmi3EnterStepMode", "fmi3EvaluateDiscreteStates", "fmi3EnterContinuousTimeMode"]


class Library:
    def __init__(self, fmu: str) -> None:
        self.md = read_model_description(fmu)
        self.dir = Path(extract(fmu))
        ident = self.md.coSimulation.modelIdentifier
        self.dll = ctypes.CDLL(str(self.dir / "binaries" / "x86_64-linux" / f"{ident}.so"))
        self.vars = list(self.md.modelVariables)
        self.n = int(next(v for v in self.vars if v.name == "n_contacts").start)
        self.h = float(self.md.defaultExperiment.stepSize)
        P, S, V, B = c_void_p, c_size_t, POINTER(c_uint32), POINTER(c_bool)
        sig = {"fmi3InstantiateCoSimulation": (P, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, V,
                                                   S, P, LOG, P]),
               "fmi3FreeInstance": (None, [P]), "fmi3SetDebugLogging": (c_int, [P, c_bool, S, POINTER(c_char_p)]),
               "fmi3EnterInitializationMode": (c_int, [P, c_bool, c_double, c_double, c_bool, c_double]),
               "fmi3DoStep": (c_int, [P, c_double, c_double, c_bool, B, B, B, POINTER(c_double)]),
               "fmi3GetFMUState": (c_int, [P, POINTER(P)]), "fmi3SetFMUState": (c_int, [P, P]),
               "fmi3FreeFMUState": (c_int, [P, POINTER(P)]),
               "fmi3SerializedFMUStateSize": (c_int, [P, P, POINTER(S)]),
               "fmi3SerializeFMUState": (c_int, [P, P, c_char_p, S]),
               "fmi3DeserializeFMUState": (c_int, [P, c_char_p, S, POINTER(P)])}
        for name in (*NEXT, *UNSUPPORTED):
            sig.setdefault(name, (c_int, [P]))
        for kind, ctype in CTYPE.items():
            sig[f"fmi3Get{kind}"] = (c_int, [P, V, S, POINTER(ctype), S])
            sig[f"fmi3Set{kind}"] = (c_int, [P, V, S, POINTER(ctype), S])
        for name, (restype, argtypes) in sig.items():
            f = getattr(self.dll, name)
            f.restype, f.argtypes = restype, argtypes
        self.messages: list[tuple[int, str]] = []
        self.logger = LOG(lambda env, status, category, message: self.messages.append(
            (status, (message or b"").decode("utf-8", "replace"))))

    def size(self, var) -> int:  # noqa: ANN001
        return self.n if var.dimensions else 1


class Slot:
    def __init__(self) -> None:
        self.c: int | None = None
        self.mode, self.t = INST, 0.0
        self.states: list[list] = []  # [pointer, mode, t]


class Harness:
    def __init__(self, lib: Library, log) -> None:  # noqa: ANN001
        self.lib, self.log = lib, log
        self.slots = [Slot(), Slot()]
        self.blobs: list[tuple[bytes, str, float]] = []
        self.calls, self.seen = 0, {}

    def call(self, name: str, *args):  # noqa: ANN002
        self.log.write(f"  {name}{tuple(a if isinstance(a, (int, float, type(None))) else '.' for a in args)}\n")
        self.lib.messages.clear()
        result = getattr(self.lib.dll, name)(*args)
        self.calls += 1
        self.log.write(f"    -> {result if isinstance(result, int) or result is None else 'instance'} "
                       f"{[m[:100] for _, m in self.lib.messages[-2:]]}\n")
        return result

    def check(self, name: str, status: int, slot: Slot | None, expect: set[int] | None = None) -> int:
        counts = self.seen.setdefault(name, {})
        counts[status] = counts.get(status, 0) + 1
        assert status in (OK, WARNING, DISCARD, ERROR), f"{name} returned {status}: {self.lib.messages}"
        if status == ERROR and slot is not None:
            assert any(s == ERROR for s, _ in self.lib.messages), f"{name}: fmi3Error without an error message"
        if expect is not None:
            assert status in expect, f"{name} returned {status}, expected {expect} in {slot.mode if slot else None}: " \
                                     f"{self.lib.messages}"
        return status

    # -- operations -------------------------------------------------------------------------
    def op_instantiate(self, slot: Slot, token: str, event_mode: bool) -> None:
        if slot.c is not None:
            self.op_free(slot, True)
        t = {"right": self.lib.md.guid.encode(), "wrong": b"{00000000-0000-0000-0000-000000000000}", "null": None}
        c = self.call("fmi3InstantiateCoSimulation", b"fuzz", t[token], b"", False, True, event_mode, False, None, 0,
                      None, self.lib.logger, None)
        assert bool(c) == (token == "right" and not event_mode), (token, event_mode, self.lib.messages)
        slot.__init__()
        slot.c = c or None

    def op_free(self, slot: Slot, free_states: bool) -> None:
        if slot.c is not None and free_states:
            for state in slot.states:
                self.check("fmi3FreeFMUState", self.call("fmi3FreeFMUState", slot.c, byref(c_void_p(state[0]))),
                           slot, {OK})
        self.call("fmi3FreeInstance", slot.c)
        slot.__init__()

    def op_simple(self, slot: Slot, name: str, start: float = 0.0) -> None:
        args = (False, 0.0, start, False, 0.0) if name == "fmi3EnterInitializationMode" else ()
        if slot.c is None:
            self.check(name, self.call(name, None, *args), None, {ERROR})
            return
        allowed = slot.mode in ALLOWED[name]
        status = self.check(name, self.call(name, slot.c, *args), slot, None if allowed else {ERROR})
        if allowed and status <= WARNING:
            slot.mode = NEXT[name]
            slot.t = start if name == "fmi3EnterInitializationMode" else 0.0 if name == "fmi3Reset" else slot.t
        elif allowed and status == ERROR:
            slot.mode = ERR

    def _refs(self, picks: list[int | str]) -> tuple[list[int], list]:
        refs, variables = [], []
        for p in picks:
            var = self.lib.vars[p % len(self.lib.vars)] if isinstance(p, int) else None
            refs.append(var.valueReference if var else {"above": len(self.lib.vars) + 5, "max": 2**32 - 1}[p])
            variables.append(var)
        return refs, variables

    def op_set(self, slot: Slot, kind: str, picks: list, values: list, extra: int) -> None:
        refs, variables = self._refs(picks)
        n_values = sum(self.lib.size(v) if v else 1 for v in variables) + extra
        data = [_convert(kind, x) for x in ((values * (n_values + 1))[:n_values] if values else [])]
        array = (CTYPE[kind] * max(1, n_values))(*data)
        name = f"fmi3Set{kind}"
        status = self.call(name, slot.c, (c_uint32 * max(1, len(refs)))(*refs), len(refs), array, n_values)
        if slot.c is None:
            self.check(name, status, None, {ERROR})
            return
        valid = extra == 0 and all(v is not None and v.type == kind for v in variables)
        structural = all(v is not None and v.name == "n_contacts" for v in variables)
        allowed = slot.mode in ({INST, CONF} if structural else ALLOWED["set"]) or (structural and not refs)
        if any(v is not None and v.name == "time" for v in variables):
            allowed = False
        outputs = any(v is not None and v.causality == "output" for v in variables)
        status = self.check(name, status, slot, {ERROR} if not (allowed and valid) or outputs else None)
        if allowed and valid and refs and status == ERROR:
            slot.mode = ERR

    def op_get(self, slot: Slot, kind: str, picks: list, extra: int) -> None:
        refs, variables = self._refs(picks)
        n_values = sum(self.lib.size(v) if v else 1 for v in variables) + extra
        name = f"fmi3Get{kind}"
        status = self.call(name, slot.c, (c_uint32 * max(1, len(refs)))(*refs), len(refs),
                           (CTYPE[kind] * max(1, n_values))(), n_values)
        valid = extra == 0 and all(v is not None and v.type == kind for v in variables)
        anytime = kind == "UInt64"  # n_contacts: readable in every state
        expect = {OK} if slot.c and valid and (anytime or slot.mode in ALLOWED["get"]) else {ERROR}
        self.check(name, status, slot if slot.c else None, expect if refs or not valid else None)

    def op_step(self, slot: Slot, t_pick: str, h_pick: str) -> None:
        h = {"h": self.lib.h, "2.5h": 2.5 * self.lib.h, "zero": 0.0, "negative": -self.lib.h, "nan": math.nan,
             "inf": math.inf, "huge": 1e300, "tiny": 1e-300}[h_pick]
        t = {"now": slot.t, "ahead": slot.t + 1.0, "behind": slot.t - 1.0, "nan": math.nan, "inf": math.inf}[t_pick]
        flags, last = [c_bool(True) for _ in range(3)], c_double(-1.0)
        status = self.call("fmi3DoStep", slot.c, t, h, False, *(byref(f) for f in flags), byref(last))
        if slot.c is None:
            self.check("fmi3DoStep", status, None, {ERROR})
            return
        bad = not (math.isfinite(h) and h > 0 and t_pick == "now")
        allowed = slot.mode == STEP
        status = self.check("fmi3DoStep", status, slot, {DISCARD, ERROR} if bad or not allowed else None)
        if not allowed:
            return
        if status <= WARNING:
            slot.t = t + h
        elif status == ERROR:
            slot.mode = ERR
        assert not any(f.value for f in flags) and last.value == slot.t, (list(flags), last.value, slot.t)

    def op_state(self, slot: Slot, what: str, index: int, damage: str) -> None:
        if slot.c is None:
            return
        states = slot.states
        if what == "get":
            ptr = c_void_p(None)
            if self.check("fmi3GetFMUState", self.call("fmi3GetFMUState", slot.c, byref(ptr)), slot, {OK}) == OK:
                states.append([ptr.value, slot.mode, slot.t])
        elif what == "set" and states:
            state = states[index % len(states)]
            self.check("fmi3SetFMUState", self.call("fmi3SetFMUState", slot.c, state[0]), slot, {OK})
            slot.mode, slot.t = state[1], state[2]
        elif what == "free" and states:
            state = states.pop(index % len(states))
            self.check("fmi3FreeFMUState", self.call("fmi3FreeFMUState", slot.c, byref(c_void_p(state[0]))), slot, {OK})
        elif what == "serialize" and states:
            state, size = states[index % len(states)], c_size_t()
            self.check("fmi3SerializedFMUStateSize", self.call("fmi3SerializedFMUStateSize", slot.c, state[0],
                                                                  byref(size)), slot, {OK})
            buffer = ctypes.create_string_buffer(size.value)
            self.check("fmi3SerializeFMUState", self.call("fmi3SerializeFMUState", slot.c, state[0], buffer,
                                                             size.value), slot, {OK})
            self.blobs.append((buffer.raw, state[1], state[2]))
        elif what == "deserialize" and self.blobs:
            blob, mode, t = self.blobs[index % len(self.blobs)]
            data = {"none": blob, "truncated": blob[:-3], "empty": b"", "garbage": b"\x01" * len(blob)}[damage]
            ptr = c_void_p(None)
            status = self.check("fmi3DeserializeFMUState", self.call("fmi3DeserializeFMUState", slot.c, data,
                                                                        len(data), byref(ptr)), slot,
                                {OK} if damage == "none" else {ERROR})
            if status == OK:
                states.append([ptr.value, mode, t])
            else:
                slot.mode = ERR  # a refused state is an error of an allowed call

    def op_other(self, slot: Slot, name: str) -> None:
        self.check(name, self.call(name, slot.c), slot if slot.c else None, {ERROR})

    def sanity(self) -> None:
        slot = Slot()
        self.op_instantiate(slot, "right", False)
        for name in ("fmi3EnterInitializationMode", "fmi3ExitInitializationMode"):
            self.op_simple(slot, name)
            assert slot.mode in (INIT, STEP), self.lib.messages
        inputs = [v for v in self.lib.vars if v.causality == "input"]
        values = [1e5 if v.name == "P" else 1e-4 if v.name == "u_rail" else 1e3 for v in inputs]
        n = sum(self.lib.size(v) for v in inputs)
        for k in range(3):
            assert self.call("fmi3SetFloat64", slot.c, (c_uint32 * len(inputs))(*[v.valueReference for v in inputs]),
                             len(inputs), (c_double * n)(*[values[0]] * n), n) == OK, self.lib.messages
            self.op_step(slot, "now", "h")
            assert slot.mode == STEP and self.seen["fmi3DoStep"].get(OK), self.lib.messages
        assert self.call("fmi3Terminate", slot.c) == OK
        self.call("fmi3FreeInstance", slot.c)


def _convert(kind: str, x):  # noqa: ANN001, ANN202
    """A drawn value as the C type of ``kind`` takes it (integers from finite numbers, else 0)."""
    if kind == "String":
        return x if isinstance(x, bytes) or x is None else str(x).encode()
    if isinstance(x, bytes) or x is None:
        return 0
    if kind in ("Int32", "UInt64"):
        x = int(x) if math.isfinite(x) else 0
        return min(max(x, 0), 2**64 - 1) if kind == "UInt64" else min(max(x, -2**31), 2**31 - 1)
    return bool(x) if kind == "Boolean" else float(x)


def draw(lib: Library, r) -> list[tuple]:  # noqa: ANN001
    """One example's operations: (name, slot, arguments...)."""
    kinds = ["Float64", "Float64", "Float64", "Int32", "Boolean", "String", "UInt64"]

    def picks() -> list:
        return [r.randrange(len(lib.vars)) if r.random() < 0.85 else r.choice(["above", "max"])
                for _ in range(r.choice([0, 1, 1, 1, 2, 3]))]

    ops = []
    for _ in range(r.randint(4, 40)):
        s, u = r.choice([0, 0, 0, 1]), r.random()
        kind = r.choice(kinds)
        if u < 0.05:
            ops.append(("instantiate", s, r.choice(["right"] * 4 + ["wrong", "null"]), r.random() < 0.1))
        elif u < 0.08:
            ops.append(("free", s, r.random() < 0.5))
        elif u < 0.3:
            name = r.choice([*NEXT, "fmi3EnterInitializationMode", "fmi3ExitInitializationMode"])
            ops.append(("simple", s, name, r.choice([0.0, 0.0, 0.0, 0.5, math.nan])))
        elif u < 0.5:
            values = [r.choice(WORDS)] if kind == "String" else [r.choice(REAL_JUNK + [2, 3, 0])
                                                                 if kind != "UInt64" else r.choice([lib.n, 0, 7])]
            ops.append(("set", s, kind, picks(), values, r.choice([0, 0, 0, 0, 1, -1])))
        elif u < 0.62:
            ops.append(("get", s, kind, picks(), r.choice([0, 0, 0, 1])))
        elif u < 0.85:
            ops.append(("step", s, r.choice(STEP_TIMES), r.choice(STEP_SIZES)))
        elif u < 0.97:
            ops.append(("state", s, r.choice(["get", "get", "set", "free", "serialize", "deserialize"]), r.randrange(4),
                        r.choice(["none"] * 3 + ["truncated", "empty", "garbage"])))
        else:
            ops.append(("other", s, r.choice(UNSUPPORTED)))
    return ops


def main(config_path: str) -> int:
    config = json.loads(Path(config_path).read_text())
    faulthandler.enable()
    lib = Library(config["fmu"])
    log = open(config["log"], "w", buffering=1)  # noqa: SIM115
    harness = Harness(lib, log)
    examples = [0]

    @seed(config["seed"])
    @settings(max_examples=config["examples"], deadline=None, database=None, suppress_health_check=list(HealthCheck),
              print_blob=False)
    @given(st.randoms(use_true_random=True))
    def fuzz(r) -> None:  # noqa: ANN001
        ops = draw(lib, r)
        note(f"operations={ops!r}")
        examples[0] += 1
        faulthandler.dump_traceback_later(float(config.get("example_timeout", 120.0)), exit=True)
        log.write(f"example {examples[0]}\n")
        harness.slots, harness.blobs = [Slot(), Slot()], []
        try:
            harness.op_instantiate(harness.slots[0], "right", False)
            for op in ops:
                log.write(f"{op!r}\n")
                getattr(harness, "op_" + op[0])(harness.slots[op[1]], *op[2:])
        finally:
            for slot in harness.slots:
                harness.op_free(slot, True)
            faulthandler.cancel_dump_traceback_later()

    fuzz()
    harness.sanity()
    print(json.dumps({"examples": examples[0], "calls": harness.calls, "statuses": harness.seen}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
