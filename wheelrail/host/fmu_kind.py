"""Which kind of FMU the fmu backend runs when the scenario leaves it to the default
(``fmus = "auto"``): with ``--fmu-dir``, the kind of the pair there (its build record; a folder
without one is the Python kind's, which refuses it, naming it, as before); else the standalone
(C) FMUs, built for the run, where there is a C compiler, else the Python FMUs (logged once:
they need no compiler).  An FMI 3.0 run (``fmi = "3"``) is always standalone.
"""
from __future__ import annotations

import functools
import logging
from pathlib import Path

from fmu_src.native.compile import NativeUnavailable, compiler_command

from ..model.choices import FmiVersion, FmuKind
from ..model.scenario import Scenario
from .interface import read_build_record

log = logging.getLogger(__name__)


def resolve_kind(kind: FmuKind, scenario: Scenario, fmu_dir: str | Path | None) -> FmuKind:
    """``kind``, or for AUTO the kind this run takes (module docstring)."""
    if kind is not FmuKind.AUTO:
        return kind
    if fmu_dir is not None:  # the kind built there (none: the Python kind's refusal, as before)
        track = Path(fmu_dir, "Track.fmu")
        record = read_build_record(track) if track.is_file() else None
        if record is not None and record.kind == FmuKind.STANDALONE.value:
            return FmuKind.STANDALONE
        if scenario.run.fmi is not FmiVersion.FMI3:
            return FmuKind.PYTHON
    if scenario.run.fmi is FmiVersion.FMI3 or _compiler():
        return FmuKind.STANDALONE
    return FmuKind.PYTHON


@functools.cache
def _compiler() -> bool:
    try:
        compiler_command()
    except NativeUnavailable as exc:
        log.warning("fmus = \"auto\": %s to build the standalone FMUs; running the Python FMUs", exc)
        return False
    return True
