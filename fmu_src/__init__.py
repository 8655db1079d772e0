"""pythonfmu slaves wrapping the physics as Track.fmu and Vehicle.fmu, and their builder.

``build_fmus(out_dir, n_masses=3)`` (from :mod:`fmu_src.build`) writes both FMUs.  This
package is also shipped inside the FMUs (only ``variables`` and ``component_slave``), so
importing it must stay light: the builder is loaded on first use.
"""
from __future__ import annotations

from typing import Any

__all__ = ["build_fmus"]


def __getattr__(name: str) -> Any:
    if name == "build_fmus":
        from .build import build_fmus

        return build_fmus
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
