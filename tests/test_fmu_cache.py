"""FMU files: a build is finished in one pass with a GUID from its content, the source digest is
computed once per process, each FMU is read from one extracted copy, the host uses fmpy's
public API (an fmi2Discard from doStep is StepRefused), and parallel cold runs share the cache."""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import fmu_src.build as build
from fmu_src.native import GUID_FILE, unavailable_reason
from wheelrail.cosim.component import InputMode
from wheelrail.errors import FMUError, StepRefused
from wheelrail.host.fmpy_subsystem import ExtractedFMU, FMUSubsystem
from wheelrail.model.fmu_parameters import track_parameters
from wheelrail.model.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
#: Cold `wheelrail run` processes started together on an empty cache.
PARALLEL_RUNS = 8


def _guid(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return re.search(rb'\sguid="([^"]+)"', z.read("modelDescription.xml")).group(1).decode()


def test_a_build_is_one_pass_with_a_guid_from_its_content(fmu_dir, tmp_path, monkeypatch):
    """Rebuilt in this process, Track.fmu is the same FMU: the same GUID (pythonfmu draws a new
    one and a new generation time per build); two zip files are written, pythonfmu's and the
    finished one."""
    written = []
    real_init = zipfile.ZipFile.__init__

    def init(self, file, mode="r", *args, **kwargs):
        if mode == "w":
            written.append(Path(file).name)
        real_init(self, file, mode, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "__init__", init)
    again = build.build_track_fmu(tmp_path / "Track.fmu")
    assert len(written) == 2, written
    assert _guid(again) == _guid(fmu_dir / "Track.fmu")
    if unavailable_reason() is None:  # wheelrail's binary, and its GUID file naming the same GUID
        with zipfile.ZipFile(again) as z:
            assert z.read(f"resources/{GUID_FILE}").decode().strip() == _guid(again)
    assert _guid(fmu_dir / "Vehicle.fmu") != _guid(again)


def test_the_source_digest_is_computed_once_per_process(monkeypatch):
    first = build.source_digest()

    def refuse(self):
        raise AssertionError(f"read {self} again")

    monkeypatch.setattr(Path, "read_bytes", refuse)
    assert all(build.source_digest() == first for _ in range(3))


def test_an_fmu_is_read_from_one_extracted_copy(fmu_dir, tmp_path):
    """The file replaced by another FMU after it was opened (as another process's build would):
    the instance still is the FMU that was read, its GUID and its variables."""
    path = tmp_path / "Track.fmu"
    shutil.copyfile(fmu_dir / "Track.fmu", path)
    opened = ExtractedFMU.open(path)
    shutil.copyfile(fmu_dir / "Vehicle.fmu", path)
    params = track_parameters(Scenario(), InputMode.SAMPLE)
    track = FMUSubsystem(opened, ["P"], params, "Track", 0.01)
    try:
        assert opened.md.guid == _guid(fmu_dir / "Track.fmu")
        track.set_inputs([98.1e3])
        track.start()
        track.do_step(0.0, 1e-4)
        assert math.isfinite(track.get_outputs(["w0"])[0])
    finally:
        track.terminate()
    assert not opened.folder.exists()  # the instance owned the copy


def test_a_discarded_step_is_step_refused(fmu_dir):
    """A NaN contact force: Track.fmu refuses the step with fmi2Discard (its state unchanged),
    which the host raises as StepRefused; it then takes the step with a finite force."""
    track = FMUSubsystem(fmu_dir / "Track.fmu", ["P"], track_parameters(Scenario(), InputMode.SAMPLE), "Track")
    try:
        track.start()
        track.set_inputs([float("nan")])
        with pytest.raises(StepRefused, match=r"Track: doStep\(0.0, 0.0001\) refused: .*`P`"):
            track.do_step(0.0, 1e-4)
        track.set_inputs([98.1e3])
        track.do_step(0.0, 1e-4)
        assert math.isfinite(track.get_outputs(["w0"])[0])
        with pytest.raises(FMUError, match="doStep"):  # time going backwards: fmi2Error, not a refusal
            track.do_step(0.0, 1e-4)
    finally:
        track.terminate()


def test_the_host_uses_only_fmpys_public_api():
    """FMUs are loaded by fmpy; the host opens no library itself but its own compiled hot calls
    (hot_calls.py: wheelrail/host/native/fmi_calls.c from the cache)."""
    for path in (ROOT / "wheelrail" / "host").glob("*.py"):
        text = path.read_text()
        if path.name == "hot_calls.py":
            assert re.findall(r"CDLL\([^\n]*", text) == ['CDLL(str(cached_library(SOURCE_DIR, "fmi_calls")))']
            text = text.replace("CDLL", "")
        for private in ("._functions", "CDLL", "calloc"):
            assert private not in text, f"{path.name} uses {private}"
        assert not re.search(r"\blibc\b", text), f"{path.name} uses libc"  # libc itself, not libcosim


@pytest.mark.slow
def test_parallel_cold_runs_all_succeed(tmp_path):
    """PARALLEL_RUNS `wheelrail run` processes on one empty cache: each may build, the first to
    publish its folder wins, and every run uses one complete folder (none fails with a wrong
    GUID because another replaced an FMU under it)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WHEELRAIL_CACHE": str(tmp_path / "cache")}
    runs = [subprocess.Popen([sys.executable, "-m", "wheelrail.cli.main", "run", "paper-fig7c", "--tend", "0.01",
                              "--backend", "fmu", "--out", str(tmp_path / f"out{i}")],
                             env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for i in range(PARALLEL_RUNS)]
    results = [(run.wait(timeout=600), run.communicate()[1]) for run in runs]
    assert [code for code, _ in results] == [0] * PARALLEL_RUNS, [err[-2000:] for _, err in results]
    folders = [p for p in (tmp_path / "cache" / "fmus").iterdir()]
    assert len(folders) == 1 and sorted(p.name for p in folders[0].iterdir()) == ["Track.fmu", "Vehicle.fmu"]
    series = {(tmp_path / f"out{i}" / "timeseries.csv").read_bytes() for i in range(PARALLEL_RUNS)}
    assert len(series) == 1
