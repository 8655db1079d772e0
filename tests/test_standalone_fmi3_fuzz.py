"""The FMI 3.0 call fuzzer (tests/fmi3_call_fuzz_driver.py: the FMI 2.0 fuzzer's properties in FMI
3 terms, plus nValues, n_contacts and fmi3DoStep's out-arguments) against the standalone FMI 3.0
Track.fmu, Vehicle.fmu and WheelRail.fmu of one contact and of the bogie: random call sequences
never crash the host and return only the documented statuses.  The seed is CI's fixed one there,
random locally (tests/seeds.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmi_fuzz_support import DRIVER3, EXAMPLES, checked_statuses, run_driver
from seeds import FMI_FUZZ_SEED as SEED
from standalone_support import standalone_trio

SCENARIOS = ("paper-fig7c-dynamic", "bogie-fig8c-dynamic")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[tuple[str, str], Path]:
    out = {}
    for name in SCENARIOS:
        for kind, path in standalone_trio(name, tmp_path_factory.mktemp("fuzz_fmi3"), "3").items():
            out[name, kind] = path
    return out


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("kind", ["Track", "Vehicle", "WheelRail"])
def test_random_fmi3_call_sequences(kind: str, scenario: str, fmus, tmp_path: Path) -> None:
    proc = run_driver({"fmu": str(fmus[scenario, kind]), "examples": EXAMPLES, "seed": SEED}, tmp_path, DRIVER3)
    statuses = checked_statuses(proc, tmp_path, SEED, "fmi3DoStep")
    assert statuses["fmi3SetFloat64"].get("3", 0) > 0  # refusals (nValues, references, states) were tried
