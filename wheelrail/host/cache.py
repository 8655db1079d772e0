"""Where the FMUs of a scenario come from: a folder the user names, or a content-addressed
cache built on demand.

:func:`ensure_fmus` takes the scenario, so the FMUs always fit its vehicle: a folder's
FMUs are checked against the scenario by their build records (refused with
:class:`~wheelrail.errors.InterfaceError` when built for another vehicle), and the cache
key holds the digest of the sources and of the vehicle (its chain length, or the contents
of its vehicle file).  Each build is published as a whole folder
(:func:`wheelrail.atomic.publish_folder`): built under a hidden name, renamed into place,
never replaced once there.  Parallel runs on an empty cache may each build; the first to
publish wins, and every run then uses that one folder.  The FMUs' GUIDs follow their content,
so two builds of the same sources and scenario are the same FMU anyway.

The cache holds the Python FMUs, which are FMI 2.0 (their records say ``fmi="2.0"``); the
standalone FMUs, FMI 2.0 or 3.0, are built per run (:mod:`wheelrail.host.standalone_files`), so
an FMI 3.0 build never lands here, and a run checks every FMU's version against its own
(:func:`~wheelrail.host.interface.check_fmi_version`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from fmu_src.build import build_scenario_fmus, build_track_fmu, source_digest

from ..atomic import cache_root, publish_folder
from ..errors import ScenarioError
from ..model.build_record import BuildRecord
from ..model.scenario import Scenario
from .interface import check_build

FMU_NAMES = ("Track.fmu", "Vehicle.fmu")


def default_fmu_cache() -> Path:
    """``fmus`` in the cache root (:func:`wheelrail.atomic.cache_root`)."""
    return cache_root() / "fmus"


def _cache_folder(scenario: Scenario, source: str) -> Path:
    wanted = BuildRecord.vehicle_of(scenario)
    kind = f"N{wanted.n_dofs}" if not wanted.vehicle_digest else f"V{wanted.vehicle_digest}"
    return default_fmu_cache() / f"{source}-{kind}"


def _cached(folder: Path, names: tuple[str, ...], build: Callable[[Path], object]) -> tuple[Path, ...]:
    """The files ``names`` of the cache ``folder``, published by ``build(tmp)`` if absent."""
    publish_folder(folder, build)
    paths = tuple(folder / name for name in names)
    missing = [p.name for p in paths if not p.is_file()]
    if missing:  # not one of this code's folders (they are published whole)
        raise ScenarioError(f"the FMU cache folder {folder} has no {', '.join(missing)}: delete the folder")
    return paths


def check_fmus(scenario: Scenario, track: Path, vehicle: Path, source: str | None = None) -> None:
    """Refuse Track.fmu and Vehicle.fmu that were not built for ``scenario``."""
    check_build(track, BuildRecord("Track", contacts=scenario.n_contacts), source)
    check_build(vehicle, BuildRecord.vehicle_of(scenario), source)


def _ensure_track(n_contacts: int, fmu_dir: str | Path | None, source: str) -> Path:
    """Track.fmu for ``n_contacts`` wheels alone: from ``fmu_dir`` (checked), else the cache."""
    if fmu_dir is not None:
        track = Path(fmu_dir) / FMU_NAMES[0]
        if not track.is_file():
            raise ScenarioError(f"--fmu-dir {str(fmu_dir)!r} holds no {track.name}")
        check_build(track, BuildRecord("Track", contacts=n_contacts), source)
        return track
    folder = default_fmu_cache() / f"{source}-T{n_contacts}"
    return _cached(folder, FMU_NAMES[:1], lambda tmp: build_track_fmu(tmp / FMU_NAMES[0], n_contacts))[0]


def ensure_fmus(scenario: Scenario, fmu_dir: str | Path | None = None) -> tuple[Path, Path]:
    """Paths of Track.fmu and Vehicle.fmu for ``scenario``: from ``fmu_dir`` (checked), else
    from the cache, built there if needed.  With a ``vehicle_fmu`` (another tool's) only
    Track.fmu is wheelrail's; the vehicle is that file, as it is."""
    source = source_digest()
    if scenario.vehicle.vehicle_fmu:
        return _ensure_track(scenario.n_contacts, fmu_dir, source), Path(scenario.vehicle.vehicle_fmu)
    if fmu_dir is not None:
        d = Path(fmu_dir)
        track, vehicle = (d / name for name in FMU_NAMES)
        for path in (track, vehicle):
            if not path.is_file():
                raise ScenarioError(f"--fmu-dir {str(d)!r} holds no {path.name}")
        check_fmus(scenario, track, vehicle, source)
        return track, vehicle
    track, vehicle = _cached(_cache_folder(scenario, source), FMU_NAMES,
                             lambda tmp: build_scenario_fmus(scenario, tmp))
    return track, vehicle
