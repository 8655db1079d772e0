"""The package's one dependency rule, checked on the import graph (deferred imports inside
functions and TYPE_CHECKING imports count: grimp reads every import statement).

* the layer contracts of pyproject.toml ([tool.importlinter]), run with import-linter;
* no import cycle anywhere in the project's packages;
* the physics packages import nothing but numpy, scipy and the standard library;
* each FMU slave imports nothing outside what the FMUs ship (fmu_src.build.SHIPPED).
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest

grimp = pytest.importorskip("grimp")
importlinter_cli = pytest.importorskip("importlinter.cli")

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("track_model", "vehicle_model", "fmu_src", "wheelrail")
PHYSICS = ("track_model", "vehicle_model")
SLAVES = ("fmu_src.wheelrail_track_slave", "fmu_src.wheelrail_vehicle_slave", "fmu_src.wheelrail_coupled_slave")


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph(*PACKAGES, include_external_packages=True, cache_dir=None)


def test_layer_contracts_are_kept(capsys):
    # import-linter configures logging with disable_existing_loggers: the package's loggers that
    # exist already would stay disabled for the tests after this one (their caplog sees nothing)
    before = {name: lg.disabled for name, lg in logging.Logger.manager.loggerDict.items()
              if isinstance(lg, logging.Logger)}
    try:
        code = importlinter_cli.lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True)
    finally:
        for name, disabled in before.items():
            logging.getLogger(name).disabled = disabled
    out = capsys.readouterr().out
    assert code == 0, out


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    modules = sorted(m for m in graph.modules if m.split(".")[0] in PACKAGES)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in modules:
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child.split(".")[0] not in PACKAGES:
                    continue
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(child)))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        component.append(m)
                        if m == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_there_is_no_import_cycle(graph):
    assert _cycles(graph) == []


def _external(module: str) -> bool:
    return module.split(".")[0] not in PACKAGES


def test_physics_imports_only_numpy_scipy_and_the_standard_library(graph):
    allowed = {"numpy", "scipy"} | set(sys.stdlib_module_names)
    bad = {}
    for module in graph.modules:
        if module.split(".")[0] not in PHYSICS:
            continue
        for imported in graph.find_modules_directly_imported_by(module):
            top = imported.split(".")[0]
            if _external(imported) and top not in allowed:
                bad[module] = imported
            elif not _external(imported) and top != module.split(".")[0]:
                bad[module] = imported  # the two physics packages do not import each other (or wheelrail)
    assert bad == {}


def _shipped(module: str) -> bool:
    from fmu_src.build import SHIPPED

    path = module.replace(".", "/")
    return any(path == entry.removesuffix(".py")
               or path.startswith(entry.removesuffix("/__init__.py").removesuffix(".py") + "/")
               or (entry.endswith("/__init__.py") and path == entry.removesuffix("/__init__.py"))
               for entry in SHIPPED)


@pytest.mark.parametrize("slave", SLAVES)
def test_fmu_slaves_import_only_what_the_fmus_ship(graph, slave):
    reached = graph.find_upstream_modules(slave)
    missing = sorted(m for m in reached if not _external(m) and not _shipped(m))
    assert missing == []
