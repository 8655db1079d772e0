"""Compile :data:`SOURCE` (``fmi2_python.c``) into an FMU binary and put it into built FMUs.

* :func:`compile_native_library` ``(model_identifier, out_dir)`` writes
  ``out_dir/<model_identifier>.so``, linked to this interpreter's libpython (``-lpython3.X``,
  with an rpath to its LIBDIR: hosts need no LD_PRELOAD), or returns None with a warning.
* :func:`native_binary` ``(model_identifier)`` and :func:`guid_entry` ``(guid)``: the zip
  entries that :mod:`fmu_src.build` writes while it finishes an FMU (one pass);
* :func:`install_native_library` ``(fmu_path)`` replaces ``binaries/linux64/<id>.so`` in an
  existing .fmu, and adds ``resources/fmi2_python_guid.txt`` and ``resources/fmi2_python_helpers.py``
  (the binary's Python part); False with a warning when it
  cannot (the FMU then keeps pythonfmu's binary).

The library is compiled once per (source hash, Python build) into a cache folder
(``$WHEELRAIL_NATIVE_CACHE``, default ``<tmp>/wheelrail-fmi2-python-<uid>``), so that
building several FMUs compiles once.  Standard library only, and wheelrail's atomic write
(:mod:`wheelrail.atomic`) for the cached library and rewritten FMUs.
"""
from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from wheelrail.atomic import atomic_path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "fmi2_python.c"
HEADER = HERE / "fmi2_types.h"
#: The Python part of the binary (load the slave class, read its variables, describe an
#: exception), shipped in every FMU's resources as :data:`HELPERS_FILE`.
HELPERS = HERE / "fmi2_python_helpers.py"
#: The resources file naming the FMU's GUID, for hosts that extract no modelDescription.xml.
#: The one definition: the C source gets it (and HELPERS_FILE) as a -D from :func:`_command`.
GUID_FILE = "fmi2_python_guid.txt"
HELPERS_FILE = HELPERS.name
#: The FMI 2.0 platform folder this library is built for.
PLATFORM = "linux64"
#: The date of the zip entries this module writes (fixed: the same library, the same entry).
ENTRY_DATE = (2020, 1, 1, 0, 0, 0)

#: Warnings are errors, always (not only in CI): the source compiles clean with gcc and clang.
WARNING_FLAGS = ("-Wall", "-Wextra", "-Werror")
_CFLAGS = ("-std=c99", "-O2", *WARNING_FLAGS, "-fPIC", "-fvisibility=hidden", "-shared")
#: ``WHEELRAIL_NATIVE_SANITIZE=1`` builds with AddressSanitizer and UndefinedBehaviorSanitizer
#: (for tests/test_native_sanitizers.py: a host built with the same flags loads it); the
#: flags are part of the cache key, so a sanitized library never replaces a plain one.
SANITIZE_ENV = "WHEELRAIL_NATIVE_SANITIZE"
SANITIZER_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer", "-g")
#: nodelete: a host's dlclose never unmaps the library nor libpython, which Python's objects
#: and threads still use; defs: an unresolved symbol fails the link, not the host.
_LDFLAGS = ("-Wl,-z,nodelete", "-Wl,-z,defs")


class NativeUnavailable(RuntimeError):
    """Why the native library cannot be built here."""


def compiler_command() -> list[str]:
    """The C compiler command: $CC or sysconfig's CC if it exists, else cc or gcc on PATH (the
    one choice of every C build here: this binary and the standalone FMUs)."""
    candidates = []
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC")
    if cc:
        candidates.append(shlex.split(cc))
    candidates += [["cc"], ["gcc"]]
    for command in candidates:
        if command and shutil.which(command[0]):
            return [shutil.which(command[0]) or command[0], *command[1:]]
    raise NativeUnavailable("no C compiler (sysconfig CC, cc or gcc)")


def _python_build() -> tuple[Path, Path, str]:
    """(include dir, LIBDIR, library name for -l) of this interpreter's shared libpython."""
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise NativeUnavailable(f"no Python headers ({include / 'Python.h'} does not exist)")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise NativeUnavailable("this Python has no shared libpython (built without --enable-shared)")
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    ldlibrary = sysconfig.get_config_var("LDLIBRARY") or ""
    if not ldlibrary.startswith("lib") or ".so" not in ldlibrary or not (libdir / ldlibrary).exists():
        raise NativeUnavailable(f"no shared libpython ({libdir / ldlibrary} does not exist)")
    return include, libdir, ldlibrary[3:ldlibrary.index(".so")]


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _command(output: Path) -> list[str]:
    include, libdir, lib = _python_build()
    return [
        *compiler_command(), *_CFLAGS, f"-I{include}", f"-I{HERE}",
        # a C host gets this interpreter's environment (its venv's packages) if it still exists
        f"-DFMI2_PYTHON_EXECUTABLE={_c_string(sys.executable)}",
        f"-DFMI2_GUID_FILE={_c_string(GUID_FILE)}", f"-DFMI2_HELPERS_FILE={_c_string(HELPERS_FILE)}",
        *(SANITIZER_FLAGS if os.environ.get(SANITIZE_ENV) == "1" else ()),
        "-o", str(output), str(SOURCE),
        f"-L{libdir}", f"-l{lib}", f"-Wl,-rpath,{libdir}", *_LDFLAGS,
    ]


def cache_dir() -> Path:
    """Where compiled libraries are kept."""
    default = Path(tempfile.gettempdir()) / f"wheelrail-fmi2-python-{os.getuid()}"
    return Path(os.environ.get("WHEELRAIL_NATIVE_CACHE", default))


def _key() -> str:
    digest = hashlib.sha256()
    for part in (SOURCE.read_bytes(), HEADER.read_bytes(), repr(_command(Path("out.so"))).encode(),
                 sys.version.encode()):
        digest.update(part)
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def compiled_library() -> Path:
    """The cached library for this source and Python, compiled if missing.  Raises
    :class:`NativeUnavailable` with the reason when it cannot be built."""
    if not (sys.platform.startswith("linux") and os.uname().machine == "x86_64"):
        raise NativeUnavailable(f"only {PLATFORM} (x86_64 Linux) is supported, not {sys.platform}")
    folder = cache_dir()
    target = folder / f"fmi2_python-{_key()}.so"
    folder.mkdir(parents=True, exist_ok=True)
    if folder.stat().st_uid != os.getuid():  # a library from a folder someone else controls: no
        raise NativeUnavailable(f"the cache folder {folder} belongs to another user (set WHEELRAIL_NATIVE_CACHE)")
    if target.is_file():
        return target
    with atomic_path(target, mode=0o777) as tmp:  # concurrent builds each write their own temporary
        proc = subprocess.run(_command(tmp), capture_output=True, text=True)
        if proc.returncode != 0:
            detail = (proc.stderr or proc.stdout).strip().splitlines()[:5]
            raise NativeUnavailable("compilation failed: " + " | ".join(detail))
    return target


def unavailable_reason() -> str | None:
    """None if the library can be built here, else why not (no warning)."""
    try:
        compiled_library()
    except (NativeUnavailable, OSError) as exc:
        return str(exc)
    return None


def _fallback(reason: object) -> None:
    warnings.warn(f"fmi2_python native library not used: {reason}; the FMU keeps pythonfmu's binary",
                  RuntimeWarning, stacklevel=3)


def compile_native_library(model_identifier: str, out_dir: Path) -> Path | None:
    """Write ``out_dir/<model_identifier>.so``; None (with a warning saying why) if no
    compiler, Python headers or shared libpython exist."""
    try:
        library = compiled_library()
    except (NativeUnavailable, OSError) as exc:
        _fallback(exc)
        return None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dest = out / f"{model_identifier}.so"
    shutil.copyfile(library, dest)
    dest.chmod(0o755)
    return dest


def _model_description(fmu: zipfile.ZipFile) -> tuple[str, str]:
    """(modelIdentifier of CoSimulation, guid) of an FMU."""
    root = ET.fromstring(fmu.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    if cs is None or not cs.get("modelIdentifier"):
        raise ValueError("modelDescription.xml has no CoSimulation modelIdentifier")
    return cs.get("modelIdentifier"), root.get("guid", "")


def _entry(name: str, mode: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=ENTRY_DATE)
    info.external_attr = (0o100000 | mode) << 16  # a regular file with this mode
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def native_binary(identifier: str) -> list[tuple[zipfile.ZipInfo, bytes]] | None:
    """The zip entries of this library for an FMU ``identifier``, with their bytes:
    ``binaries/linux64/<identifier>.so`` and its Python part ``resources/`` :data:`HELPERS_FILE`;
    None, with a warning saying why, if it cannot be built here."""
    try:
        library = compiled_library()
    except (NativeUnavailable, OSError) as exc:
        _fallback(exc)
        return None
    return [(_entry(f"binaries/{PLATFORM}/{identifier}.so", 0o755), library.read_bytes()),
            (_entry(f"resources/{HELPERS_FILE}", 0o644), HELPERS.read_bytes())]


def guid_entry(guid: str) -> tuple[zipfile.ZipInfo, bytes]:
    """The zip entry ``resources/fmi2_python_guid.txt`` naming ``guid``, and its bytes."""
    return _entry(f"resources/{GUID_FILE}", 0o644), (guid + "\n").encode()


def install_native_library(fmu_path: Path) -> bool:
    """Replace ``binaries/linux64/<modelIdentifier>.so`` of the FMU ``fmu_path`` by this
    library (with its helpers, :data:`HELPERS`) and write ``resources/fmi2_python_guid.txt``.
    The FMU is rewritten beside itself and swapped in atomically
    (:func:`wheelrail.atomic.atomic_path`).  False, with a warning, when the library cannot
    be built (the FMU is then unchanged).  wheelrail's own builds
    put the library in while they finish the FMU (:mod:`fmu_src.build`), in the same pass."""
    fmu_path = Path(fmu_path)
    with zipfile.ZipFile(fmu_path) as src:
        identifier, guid = _model_description(src)
    binary = native_binary(identifier)
    if binary is None:
        return False
    added = [*binary, guid_entry(guid)]
    names = {info.filename for info, _ in added}
    with atomic_path(fmu_path) as tmp:
        with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                if item.filename not in names:
                    dst.writestr(item, src.read(item.filename))
            for info, data in added:
                dst.writestr(info, data)
    return True
