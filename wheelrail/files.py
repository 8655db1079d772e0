"""Reading a user's input file: every failure a one-line ScenarioError naming the file.

TOML (scenario, vehicle, track and sweep files) and CSV profiles are read as UTF-8 text (a BOM
is dropped); binary content, a folder where a file belongs, or a missing file are reported as
such, never as a bare decoding error.  The foundation's counterpart of :mod:`wheelrail.atomic`
(writing): the I/O layer reads the files a scenario names with it
(:mod:`wheelrail.io.scenario_files`), and so do the FMU slaves for the files their parameters
name at run time (:mod:`fmu_src.component_slave`); the model layer opens no file, it parses
what it is handed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

from .errors import ScenarioError


def read_text(path: str | Path, what: str, key: str | None = None) -> str:
    """The text of file ``path``; ``what`` names it in messages ("scenario file", ...)."""
    p = Path(path)
    if p.is_dir():
        raise ScenarioError(f"{what} {str(path)!r} is a folder, not a file", key=key)
    if not p.exists():  # a regular file, or a pipe (a shell's <(...), a FIFO)
        raise ScenarioError(f"{what} {str(path)!r} does not exist", key=key)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{what} {str(path)!r} cannot be read: {exc.strerror or exc}", key=key) from None
    try:
        text = data.decode("utf-8-sig")  # utf-8-sig: a leading BOM is not part of the first row
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{what} {p.name} is not UTF-8 text (byte {exc.start} is {data[exc.start]:#04x}); is it a binary file?",
            key=key,
        ) from None
    if "\x00" in text:
        raise ScenarioError(f"{what} {p.name} is not a text file (it holds NUL bytes)", key=key)
    return text


def read_toml(path: str | Path, what: str, key: str | None = None) -> dict[str, Any]:
    """The table of a TOML file; a one-line ScenarioError naming the ``what`` file otherwise."""
    text = read_text(path, what, key)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{what} {Path(path).name}: invalid TOML: {exc}", key=key) from None


def resolve_relative(value: str, base_dir: Path | None) -> str:
    """A file key's path: absolute as given, relative to ``base_dir`` (the folder of the file
    that names it) when there is one, else as given (relative to the working directory)."""
    if not value or base_dir is None or Path(value).is_absolute():
        return value
    return str((base_dir / value).resolve())


def shipped_or_given(path: str | Path, folder: Path) -> Path:
    """``path``, or the file of that bare name in ``folder`` (the shipped vehicles or tracks)
    when ``path`` is no file and has no folder part."""
    p = Path(path)
    shipped = folder / p.name
    if not p.is_file() and p.parent == Path(".") and shipped.is_file():
        return shipped
    return p


def shipped_names(folder: Path) -> str:
    """The shipped TOML files of ``folder``, for messages ("a.toml, b.toml")."""
    return ", ".join(sorted(q.name for q in folder.glob("*.toml")))
