"""The FMU backend's hot FMI calls (wheelrail.host.hot_calls): the compiled calls of
wheelrail/host/native/fmi_calls.c and the bare prototypes used without a C compiler, each
against fake FMI functions that record what they get (tests/c_host/fake_fmi.c), the compiled
ones also under AddressSanitizer + UndefinedBehaviorSanitizer in a process without Python, and
both on the standalone pair end to end: the same FMU calls with the same arguments, so the same
results bit for bit.
"""
from __future__ import annotations

import logging
import subprocess
from ctypes import CDLL, Structure, addressof, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import wheelrail.host.hot_calls as hot
from fmu_src.native.compile import WARNING_FLAGS
from fmu_src.standalone_build import build_standalone_fmus
from native_support import NO_COMPILER, c_compiler, compile_sanitized, without_compiler
from wheelrail.io.scenario_files import builtin
from wheelrail.run import run_scenario

C_HOST = Path(__file__).parent / "c_host"


class FakeRecord(Structure):
    """tests/c_host/fake_fmi.h's FakeRecord."""

    _fields_ = [("status", c_int), ("terminate", c_int), ("calls", c_int), ("no_set_prior", c_int),
                ("vr", c_uint * 8), ("n_vr", c_size_t), ("n_values", c_size_t), ("values", c_double * 8),
                ("t", c_double), ("h", c_double), ("offset", c_double)]


@pytest.fixture(scope="module")
def fake_library(tmp_path_factory) -> CDLL:
    so = tmp_path_factory.mktemp("fake_fmi") / "fake_fmi.so"
    subprocess.run([c_compiler(), "-std=c99", *WARNING_FLAGS, "-O2", "-fPIC", "-shared", "-o", str(so),
                    str(C_HOST / "fake_fmi.c")], check=True)
    return CDLL(str(so))


@pytest.fixture(params=["compiled", "bare"])
def mode(request, monkeypatch) -> str:
    """The calls compiled (skipped without a compiler), or forced to the bare prototypes."""
    if request.param == "compiled" and not hot.compiled():
        pytest.skip("no C compiler: the hot calls are bare prototypes")
    if request.param == "bare":
        monkeypatch.setattr(hot, "_library", lambda: None)
    return request.param


def _fake(library: CDLL) -> tuple[SimpleNamespace, FakeRecord]:
    record = FakeRecord()
    return SimpleNamespace(dll=library, component=c_void_p(addressof(record))), record


@pytest.mark.parametrize("fmi3", [False, True])
def test_the_array_calls_pass_every_argument(fake_library, mode, fmi3) -> None:
    fmu, record = _fake(fake_library)
    vr, values = (c_uint * 3)(7, 9, 11), (c_double * 4)(1.5, -2.5, 3.5, 4.5)
    n_values = 4 if fmi3 else 3
    set_name, get_name = ("fmi3SetFloat64", "fmi3GetFloat64") if fmi3 else ("fmi2SetReal", "fmi2GetReal")
    record.status = 1
    assert hot.array_call(fmu, set_name, vr, values, n_values)() == 1
    assert (record.n_vr, list(record.vr[:3]), record.n_values) == (3, [7, 9, 11], n_values)
    assert list(record.values[:n_values]) == list(values[:n_values])
    record.status, record.offset = 0, 100.0
    get = hot.array_call(fmu, get_name, vr, values, n_values)
    assert get() == 0 and get() == 0 and record.calls == 3
    assert list(values) == ([107.0, 109.25, 111.5, 100.75] if fmi3 else [107.0, 109.25, 111.5, 4.5])


def test_an_array_call_keeps_its_arrays_alive(fake_library, mode) -> None:
    """The block holds the arrays' addresses only; the call keeps the arrays themselves."""
    import gc

    fmu, record = _fake(fake_library)
    get = hot.array_call(fmu, "fmi2GetReal", (c_uint * 2)(3, 4), (c_double * 2)(), 2)
    gc.collect()
    record.offset = 1.0
    assert get() == 0 and list(record.vr[:2]) == [3, 4] and list(get.keep[2]) == [4.0, 5.25]


@pytest.mark.parametrize("fmi3", [False, True])
def test_the_step_call_passes_t_and_h_and_returns_the_out_arguments(fake_library, mode, fmi3) -> None:
    fmu, record = _fake(fake_library)
    block, step = hot.step_call(fmu, fmi3)
    record.status, record.terminate = 2, 1
    block.t, block.h = 0.25, 8e-5
    assert step() == 2
    assert (record.t, record.h, record.no_set_prior, record.calls) == (0.25, 8e-5, 1, 1)
    if fmi3:
        assert block.terminate and not block.event_handling_needed and not block.early_return
        assert block.last_successful_time == 0.25 + 8e-5
    record.terminate = 0
    block.t = 0.5
    step()
    assert record.t == 0.5 and not block.terminate


def test_the_calls_under_the_sanitizers_without_python(tmp_path: Path) -> None:
    exe = compile_sanitized([C_HOST / "calls_host.c", C_HOST / "fake_fmi.c", hot.SOURCE_DIR / "fmi_calls.c"],
                            tmp_path / "calls_host", ("-O2", "-I", str(hot.SOURCE_DIR), "-I", str(C_HOST)))
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, env={"ASAN_OPTIONS": "detect_leaks=1"})
    assert run.returncode == 0 and run.stdout.strip() == "calls ok", run.stderr


def test_without_a_compiler_the_calls_are_bare_prototypes(caplog, fake_library) -> None:
    with without_compiler(hot), caplog.at_level(logging.INFO, logger=hot.__name__):
        assert not hot.compiled()
        fmu, record = _fake(fake_library)
        block, step = hot.step_call(fmu, True)
        block.t, block.h = 1.0, 0.5
        assert step() == 0 and record.t == 1.0 and block.last_successful_time == 1.5
    assert [r.getMessage() for r in caplog.records].count(
        f"FMI host: the compiled hot calls are unavailable ({NO_COMPILER}); calling through ctypes prototypes") == 1


@pytest.fixture(scope="module")
def pair_runs(tmp_path_factory) -> dict:
    """paper-fig8c-dynamic (0.06 s) through the standalone pair, FMI 2.0 and 3.0, with the
    compiled calls and with the bare prototypes."""
    if not hot.compiled():
        pytest.skip("no C compiler")
    s = builtin("paper-fig8c-dynamic").replace(fmus="standalone", tend=0.06, x_obs=[])
    folders = {fmi: tmp_path_factory.mktemp(f"pair{fmi}") for fmi in ("2", "3")}
    for fmi, folder in folders.items():
        build_standalone_fmus(s, folder, fmi)
    runs = {}
    with pytest.MonkeyPatch.context() as mp:
        for mode in ("compiled", "bare"):
            if mode == "bare":
                mp.setattr(hot, "_library", lambda: None)
            for fmi, folder in folders.items():
                runs[mode, fmi] = run_scenario(s.replace(fmi=fmi), backend="fmu", fmu_dir=folder).result
    return runs


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_the_standalone_pair_gives_the_same_bits_either_way(pair_runs, fmi) -> None:
    compiled, bare = pair_runs["compiled", fmi], pair_runs["bare", fmi]
    assert compiled.status == bare.status == "ok"
    for series in ("P", "w0", "u_rail", "w"):
        assert np.array_equal(getattr(compiled, series), getattr(bare, series)), series
    assert np.array_equal(compiled.iterations, bare.iterations)
