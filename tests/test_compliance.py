"""Two independent FMI 2.0 compliance checks on every FMU the package builds:

* ``fmpy.validation.validate_fmu`` must return no message;
* ``fmutool -input X.fmu -check`` (fmu-manipulation-toolbox) must exit 0 after running
  both its conformity (schema) and its semantic checks.

The FMUs come from fixtures named in :data:`FMU_FIXTURES`; each returns the path of one
FMU.  To put another FMU under these checks, write a fixture that builds it (session scope)
and append its name to the list.  The dynamic rail response is a parameter of Track.fmu
(``track_model``), not a different FMU.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Callable

import pytest

#: What ``fmutool -check`` prints when each of its two passes found nothing (version 2.0).
FMUTOOL_PASSES = (
    "This FMU seems to be compliant with FMI-2.0.",  # schema / generic conformity
    "No semantic error against the FMI-2 standard.",  # semantic checks
)


def _built(kind: str, n_masses: int) -> Callable:
    """A session fixture returning the ``kind`` ("track" | "vehicle") FMU of the N build."""

    @pytest.fixture(scope="session")
    def fixture(fmu_build) -> Path:
        return getattr(fmu_build(n_masses), kind)

    fixture.__doc__ = f"{kind.capitalize()}.fmu of the build for a vehicle of {n_masses} masses."
    return fixture


track_fmu_n1 = _built("track", 1)
track_fmu_n3 = _built("track", 3)
track_fmu_n4 = _built("track", 4)
vehicle_fmu_n1 = _built("vehicle", 1)
vehicle_fmu_n3 = _built("vehicle", 3)
vehicle_fmu_n4 = _built("vehicle", 4)

#: Fixtures producing the FMUs under test (append yours).
FMU_FIXTURES: list[str] = [
    "track_fmu_n1",
    "track_fmu_n3",
    "track_fmu_n4",
    "vehicle_fmu_n1",
    "vehicle_fmu_n3",
    "vehicle_fmu_n4",
    "vehicle_toml_fmu",  # conftest: Vehicle.fmu of the resilient-wheel vehicle file (issue 5, point 5)
    "coupled_fmu",  # conftest: WheelRail.fmu, the coupled-system FMU of paper-fig8c (issue 5, point 4)
]


def fmutool_command() -> list[str]:
    """``fmutool`` of the running interpreter's environment (the venv's script, or the
    package's console entry point when the script is not on PATH)."""
    script = Path(sys.executable).with_name("fmutool")
    if script.is_file():
        return [str(script)]
    found = shutil.which("fmutool")
    if found:
        return [found]
    pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")


def run_fmutool_check(fmu: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        fmutool_command() + ["-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("fixture_name", FMU_FIXTURES)
def test_fmpy_validate_fmu(fixture_name: str, request) -> None:
    from fmpy.validation import validate_fmu

    fmu = request.getfixturevalue(fixture_name)
    assert validate_fmu(str(fmu)) == []


@pytest.mark.parametrize("fixture_name", FMU_FIXTURES)
def test_fmutool_check(fixture_name: str, request) -> None:
    fmu = request.getfixturevalue(fixture_name)
    result = run_fmutool_check(fmu)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert f"READING Input='{fmu}'" in output, output  # it read this FMU ...
    for line in FMUTOOL_PASSES:  # ... and ran both passes
        assert line in output, output
    assert "ERROR" not in output, output


def test_both_checkers_catch_a_broken_model_structure(track_fmu_n3: Path, tmp_path: Path) -> None:
    """Negative control: without ModelStructure/Outputs (what pythonfmu alone gets wrong)
    both checkers fail, so the passes above mean something."""
    from fmpy.validation import validate_fmu

    broken = tmp_path / "Track.fmu"
    with zipfile.ZipFile(track_fmu_n3) as src, zipfile.ZipFile(broken, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<Outputs>.*?</Outputs>", b"", data, flags=re.S)
            dst.writestr(item, data)
    assert validate_fmu(str(broken)) != []
    result = run_fmutool_check(broken)
    assert result.returncode != 0
    assert "is not listed in <Outputs>" in result.stdout + result.stderr
