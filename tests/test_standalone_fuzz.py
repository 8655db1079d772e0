"""The FMI call fuzzer (tests/fmi_call_fuzz_driver.py, see tests/test_fmi_call_fuzz.py) against
the standalone (C) Track.fmu, Vehicle.fmu and WheelRail.fmu, of one contact (the chain on the dynamic track) and of
several (the bogie's vehicle file, two wheels, on the dynamic track), and the Track.fmu of every
tabulated irregularity with a wheel flat (test_standalone_fmus.irregular): random call sequences never
crash the host and return only the documented statuses, with the same state-machine properties as
the Python FMUs.
The seed is CI's fixed one there, random locally (tests/seeds.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmi_fuzz_support import EXAMPLES, checked_statuses, run_driver
from fmu_src.standalone_build import build_standalone_track
from seeds import FMI_FUZZ_SEED as SEED
from standalone_support import standalone_trio
from test_standalone_fmus import irregular


SCENARIOS = ("paper-fig7c-dynamic", "bogie-fig8c-dynamic")
IRREGULAR = "irregular"


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[tuple[str, str], Path]:
    out = {}
    for name in SCENARIOS:
        for kind, path in standalone_trio(name, tmp_path_factory.mktemp("fuzz_sa")).items():
            out[name, kind] = path
    folder = tmp_path_factory.mktemp("fuzz_sa_irregular")
    out[IRREGULAR, "Track"] = build_standalone_track(irregular(folder), folder / "Track.fmu")
    return out


@pytest.mark.parametrize("scenario, kind", [(name, kind) for name in SCENARIOS
                                                   for kind in ("Track", "Vehicle", "WheelRail")]
                         + [(IRREGULAR, "Track")])
def test_random_call_sequences_on_standalone_fmus(kind: str, scenario: str, fmus, tmp_path: Path) -> None:
    proc = run_driver({"fmu": str(fmus[scenario, kind]), "examples": EXAMPLES, "seed": SEED}, tmp_path)
    checked_statuses(proc, tmp_path, SEED)
