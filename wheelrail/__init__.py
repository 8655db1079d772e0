"""wheelrail: FMI 2.0 co-simulation of railway vehicle-track interaction.

The public Python API, imported lazily (this module imports nothing at load, so the FMUs,
which carry the package's lower layers, stay light)::

    import wheelrail
    s = wheelrail.builtin("paper-fig8c").replace(v=80.0)
    run = wheelrail.run_scenario(s, backend="direct")

``Scenario``, ``builtin``, ``replaced`` (``Scenario.replace`` that reads the files of changed
file keys), ``load_scenario`` (built-in name, TOML or SSP file),
``run_scenario``, ``build_fmus``, ``export_ssp`` and ``load_ssp``.  The layers and where
everything lives: docs/architecture.md.
"""
from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

#: Public name -> (module, attribute).
_API = {
    "Scenario": ("wheelrail.model.scenario", "Scenario"),
    "builtin": ("wheelrail.io.scenario_files", "builtin"),
    "replaced": ("wheelrail.io.scenario_files", "replaced"),
    "load_scenario": ("wheelrail.io.resolve", "load_scenario"),
    "run_scenario": ("wheelrail.run.scenario", "run_scenario"),
    "build_fmus": ("fmu_src.build", "build_fmus"),
    "export_ssp": ("wheelrail.io.ssp", "export_ssp"),
    "load_ssp": ("wheelrail.io.ssp", "load_ssp"),
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    try:
        module, attribute = _API[name]
    except KeyError:
        raise AttributeError(f"module 'wheelrail' has no attribute {name!r}") from None
    return getattr(importlib.import_module(module), attribute)


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_API))
