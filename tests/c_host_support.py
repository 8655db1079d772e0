"""Compiling the C host of tests/c_host/host.c, with the native layer's own flags.

* :func:`compile_host` ``(folder, sanitize=False)`` -> the host executable: C99, warnings as
  errors (:data:`fmu_src.native.compile.WARNING_FLAGS`, the flags of the FMU binary), with
  pthread; ``sanitize`` adds :data:`fmu_src.native.compile.SANITIZER_FLAGS` (AddressSanitizer
  and UndefinedBehaviorSanitizer), so that the host can load a sanitized FMU binary.
  Skips the calling test when there is no C compiler.
* :func:`host_environment` -> the environment for the host: nothing Python-specific (the
  native binary is linked to libpython and knows its Python).
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from fmu_src.native.compile import SANITIZER_FLAGS, WARNING_FLAGS

HOST_SOURCE = Path(__file__).parent / "c_host" / "host.c"


def compile_host(folder: Path, sanitize: bool = False) -> Path:
    """``folder/host`` (or ``host_sanitized``) compiled from :data:`HOST_SOURCE`."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc or cc)")
    exe = Path(folder) / ("host_sanitized" if sanitize else "host")
    flags = [*SANITIZER_FLAGS, "-O1"] if sanitize else ["-O1"]
    proc = subprocess.run([cc, "-std=c99", *WARNING_FLAGS, *flags, "-o", str(exe), str(HOST_SOURCE), "-ldl",
                           "-lpthread"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr  # warnings are errors: the host compiles clean
    return exe


def host_environment() -> dict[str, str]:
    """The environment without PYTHON*, LD_PRELOAD or VIRTUAL_ENV."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD", "VIRTUAL_ENV"))}
