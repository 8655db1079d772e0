"""SSP 1.0 archives of a scenario: :func:`export_ssp` writes one, :func:`load_ssp` reads one
back (:mod:`wheelrail.io.ssp.export`, :mod:`wheelrail.io.ssp.load`)."""
from __future__ import annotations

from .export import export_ssp
from .load import load_ssp

__all__ = ["export_ssp", "load_ssp"]
