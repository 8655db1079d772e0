"""The C host of tests/c_host/host.c, and pythonfmu's own binary, for the native layer's tests
(and bench/valgrind_exit.py).

* :func:`compile_host` ``(folder, sanitize=False)`` -> the host executable: C99, warnings as
  errors (:data:`fmu_src.native.compile.WARNING_FLAGS`, the flags of the FMU binary), with
  pthread; ``sanitize`` adds :data:`fmu_src.native.compile.SANITIZER_FLAGS` (AddressSanitizer
  and UndefinedBehaviorSanitizer), so that the host can load a sanitized FMU binary.
  Skips the calling test when there is no C compiler.
* :func:`c_compiler` -> gcc or cc on PATH (the calling test skips without one);
  :func:`compile_sanitized` ``(sources, exe, flags)`` -> ``exe`` built with
  :data:`fmu_src.native.compile.SANITIZER_FLAGS` (the test skips without a sanitizer runtime).
* :func:`without_compiler` ``(module, finder, cache)``: a context in which ``module`` finds no C
  compiler (its ``finder``, by default ``cached_library``, raises; its cached answer, by
  default ``_library``, is made anew).
* :func:`host_environment` -> the environment for the host: nothing Python-specific (the
  native binary is linked to libpython and knows its Python).
* :func:`use_pythonfmu_binary` ``(fmu)`` puts pythonfmu 0.7's own export library
  (:func:`pythonfmu_library`) back into a built FMU, undoing ``install_native_library``
  (whose GUID and helpers files go too): the comparison FMUs.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from types import ModuleType
from typing import Iterator

from fmu_src.native.compile import (
    GUID_FILE,
    HELPERS_FILE,
    SANITIZER_FLAGS,
    WARNING_FLAGS,
)

HOST_SOURCE = Path(__file__).parent / "c_host" / "host.c"


def c_compiler() -> str:
    """gcc or cc on PATH; skips the calling test without one."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        import pytest

        pytest.skip("no C compiler (gcc or cc)")
    return cc


def compile_sanitized(sources: list[str | Path], exe: Path, flags: tuple[str, ...] = ("-O1",)) -> Path:
    """``exe`` from ``sources``: C99, warnings as errors, ``flags`` and the sanitizers; skips the
    calling test when the compiler has no sanitizer runtime."""
    proc = subprocess.run([c_compiler(), "-std=c99", *WARNING_FLAGS, *flags, *SANITIZER_FLAGS, "-o", str(exe),
                           *map(str, sources)], capture_output=True, text=True, check=False)
    if proc.returncode != 0 and ("asan" in proc.stderr or "ubsan" in proc.stderr):
        import pytest

        pytest.skip(f"no sanitizer runtime for the C compiler: {proc.stderr.strip()[:300]}")
    assert proc.returncode == 0, proc.stderr
    return exe


#: What fmu_src.native.compile says without a compiler.
NO_COMPILER = "no C compiler (sysconfig CC, cc or gcc)"


@contextlib.contextmanager
def without_compiler(module: ModuleType, finder: str = "cached_library", cache: str = "_library") -> Iterator[None]:
    """``module.<cache>`` (a functools.cache) made anew, with ``module.<finder>`` (what looks for
    the compiler: cached_library, compiler_command) raising NativeUnavailable(NO_COMPILER); as
    it was afterwards."""
    from fmu_src.native.compile import NativeUnavailable

    def no_compiler(*args: object, **kwargs: object) -> None:
        raise NativeUnavailable(NO_COMPILER)

    original = getattr(module, finder)
    setattr(module, finder, no_compiler)
    getattr(module, cache).cache_clear()
    try:
        yield
    finally:
        setattr(module, finder, original)
        getattr(module, cache).cache_clear()


def compile_host(folder: Path, sanitize: bool = False) -> Path:
    """``folder/host`` (or ``host_sanitized``) compiled from :data:`HOST_SOURCE`."""
    cc = c_compiler()
    exe = Path(folder) / ("host_sanitized" if sanitize else "host")
    flags = [*SANITIZER_FLAGS, "-O1"] if sanitize else ["-O1"]
    proc = subprocess.run([cc, "-std=c99", *WARNING_FLAGS, *flags, "-o", str(exe), str(HOST_SOURCE), "-ldl",
                           "-lpthread"], capture_output=True, text=True, check=False)
    if proc.returncode != 0 and sanitize and ("asan" in proc.stderr or "ubsan" in proc.stderr):
        import pytest

        pytest.skip(f"no sanitizer runtime for the C compiler: {proc.stderr.strip()[:300]}")
    assert proc.returncode == 0, proc.stderr  # warnings are errors: the host compiles clean
    return exe


def host_environment() -> dict[str, str]:
    """The environment without PYTHON*, LD_PRELOAD or VIRTUAL_ENV."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD", "VIRTUAL_ENV"))}


def pythonfmu_library() -> Path:
    """pythonfmu 0.7's prebuilt export library (what its builder puts into an FMU)."""
    import pythonfmu

    return Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"


def use_pythonfmu_binary(fmu: Path) -> None:
    """Put :func:`pythonfmu_library` into ``fmu`` as ``binaries/linux64/<modelIdentifier>.so``
    and drop the native layer's resources files; the FMU is replaced atomically."""
    fmu = Path(fmu)
    tmp = fmu.with_name(f".{fmu.name}.pythonfmu")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        binary = next(n for n in src.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so"))
        for item in src.infolist():
            if item.filename == binary:
                dst.writestr(item, pythonfmu_library().read_bytes())
            elif item.filename not in (f"resources/{GUID_FILE}", f"resources/{HELPERS_FILE}"):
                dst.writestr(item, src.read(item.filename))
    os.replace(tmp, fmu)
