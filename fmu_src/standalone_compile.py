"""Compiling C sources: ``cc`` per translation unit, objects kept by content.

The standalone FMUs' sources (:func:`compile_sources`), and the package's own compiled kernels
(:func:`cached_library`: the rail gauges' recurrence, wheelrail.io.ring_recurrence).

A standalone FMU's sources are the same C files for every scenario but one, ``wr_data.c`` (the
build's generated data).  Each .c is compiled on its own (as a one-shot ``cc *.c`` compiles each
translation unit on its own: the same object code) into an object named by the SHA-256 of what
determines it (the compiler and its version, the flags, the file and every header beside it),
kept under ``<cache root>/standalone-objects/`` (:func:`wheelrail.atomic.cache_root`) and
published atomically, so builds running side by side share them; the objects are then linked.
A build of another scenario compiles ``wr_data.c`` alone.  A host that rebuilds the FMU from its
``sources/`` needs none of this (``cc -std=c99 ... *.c -lm``, docs/fmus.md).
"""
from __future__ import annotations

import functools
import hashlib
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Sequence

from wheelrail.atomic import atomic_path, cache_root

from .native.compile import compiler_command

#: Compiler flags of the standalone FMUs (C99, warnings as errors; -shared is the link's).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared", "-fvisibility=hidden")
#: Where the objects are kept, below the cache root.
OBJECTS = "standalone-objects"


@functools.cache
def _identity(cc: tuple[str, ...]) -> bytes:
    """What names the compiler in an object's key: its command and ``--version`` output."""
    proc = subprocess.run([*cc, "--version"], capture_output=True, check=False)
    return "\0".join(cc).encode() + b"\0" + proc.stdout


def _object(cc: tuple[str, ...], flags: Sequence[str], source: Path, headers: bytes) -> Path:
    """The object of ``source`` compiled with ``flags`` (without -shared), from the cache or made now."""
    key = hashlib.sha256(b"\0".join([_identity(cc), "\0".join(flags).encode(), source.name.encode(),
                                     source.read_bytes(), headers])).hexdigest()
    target = cache_root() / OBJECTS / f"{key}.o"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as tmp:
        proc = subprocess.run([*cc, *flags, "-I", ".", "-c", source.name, "-o", str(tmp)], capture_output=True,
                              text=True, cwd=source.parent)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling {source} failed:\n{proc.stderr}")
    return target


def compile_sources(source_dir: str | Path, output: str | Path, extra_flags: Sequence[str] = ()) -> Path:
    """Every .c of ``source_dir`` (the FMU's own sources/) compiled with :data:`CFLAGS` and
    ``extra_flags`` and linked with libm into the shared library ``output``."""
    cc, source_dir = tuple(compiler_command()), Path(source_dir)
    sources = sorted(source_dir.glob("*.c"))
    headers = b"\0".join(p.name.encode() + b"\0" + p.read_bytes() for p in sorted(source_dir.glob("*.h")))
    flags = [f for f in (*CFLAGS, *extra_flags) if f != "-shared"]
    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        objects = list(pool.map(lambda p: _object(cc, flags, p, headers), sources))
    link = [*cc, *CFLAGS, *extra_flags, "-o", str(Path(output).resolve()), *map(str, objects), "-lm"]
    proc = subprocess.run(link, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"linking {source_dir} failed:\n{proc.stderr}")
    return Path(output)


#: Where :func:`cached_library` keeps the libraries, below the cache root.
LIBRARIES = "libraries"


def cached_library(source_dir: str | Path, name: str, extra_flags: Sequence[str] = ()) -> Path:
    """The shared library of every .c of ``source_dir`` compiled as :func:`compile_sources` does:
    ``<cache root>/libraries/<name>-<key>.so``, the key the SHA-256 of the compiler, the flags
    and the sources (so an edited source is a new library), compiled and published atomically
    when missing.  Raises NativeUnavailable without a compiler, RuntimeError if it fails."""
    cc, source_dir = tuple(compiler_command()), Path(source_dir)
    files = sorted([*source_dir.glob("*.c"), *source_dir.glob("*.h")])
    key = hashlib.sha256(b"\0".join([_identity(cc), "\0".join((*CFLAGS, *extra_flags)).encode(),
                                     *(p.name.encode() + b"\0" + p.read_bytes() for p in files)])).hexdigest()
    target = cache_root() / LIBRARIES / f"{name}-{key[:20]}.so"
    if not target.is_file():
        with atomic_path(target) as tmp:
            compile_sources(source_dir, tmp, extra_flags)
    return target
