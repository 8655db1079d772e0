"""pythonfmu slaves wrapping the physics as Track.fmu, Vehicle.fmu and WheelRail.fmu, and
their builder (:mod:`fmu_src.build`).

This package is shipped inside the FMUs, so importing it must stay light: the builder
(which imports pythonfmu's builder) is loaded on first use of :func:`build_fmus`.
"""
from __future__ import annotations

from typing import Any

__all__ = ["build_fmus"]


def __getattr__(name: str) -> Any:
    if name == "build_fmus":
        from .build import build_fmus

        return build_fmus
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
