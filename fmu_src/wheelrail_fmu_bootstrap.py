"""Shipped at the top of every FMU's resources and imported first by its slave script.

In a Python host all FMUs share ``sys.modules``.  Another FMU may have imported the same
project packages from its own resources folder, since deleted (fmpy's simulate_fmu
removes its extraction folder); those modules then fail on their next lazy import.  The
slave calls :func:`forget_stale_packages` before importing anything of the project, so
the packages are imported again from its own resources.  (Its own name is unique to this
project and its code never changes meaning between builds, so sharing it is harmless.)
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence


def forget_stale_packages(packages: Sequence[str]) -> None:
    """Drop every loaded module of ``packages`` if any of them comes from a deleted file."""
    loaded = [sys.modules[name] for name in packages if name in sys.modules]
    if any(not Path(getattr(m, "__file__", None) or "").is_file() for m in loaded):
        for name in [m for m in sys.modules if m.split(".")[0] in packages]:
            del sys.modules[name]
