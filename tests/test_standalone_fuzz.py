"""The FMI call fuzzer (tests/fmi_call_fuzz_driver.py, see tests/test_fmi_call_fuzz.py) against
the standalone (C) Track.fmu and Vehicle.fmu: random call sequences never crash the host and
return only the documented statuses, with the same state-machine properties as the Python FMUs."""
from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("hypothesis")

from fmu_src.standalone_build import build_standalone_fmus  # noqa: E402
from wheelrail.model.scenario_files import builtin  # noqa: E402

DRIVER = Path(__file__).with_name("fmi_call_fuzz_driver.py")
EXAMPLES = int(os.environ.get("WHEELRAIL_FMI_FUZZ_EXAMPLES", "50"))
SEED = int(os.environ.get("WHEELRAIL_FMI_FUZZ_SEED", random.randrange(2**31)))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    track, vehicle = build_standalone_fmus(builtin("paper-fig7c-dynamic"), tmp_path_factory.mktemp("fuzz_sa"))
    return {"Track": track, "Vehicle": vehicle}


@pytest.mark.parametrize("kind", ["Track", "Vehicle"])
def test_random_call_sequences_on_standalone_fmus(kind: str, fmus, tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("x, z\n0, 0\n1, -1e-4\n2, 0\n")
    config = {"fmu": str(fmus[kind]), "examples": EXAMPLES, "seed": SEED, "log": str(tmp_path / "calls.log"),
              "csv": str(tmp_path / "p.csv"), "example_timeout": 120.0}
    (tmp_path / "config.json").write_text(json.dumps(config))
    proc = subprocess.run([sys.executable, str(DRIVER), str(tmp_path / "config.json")], capture_output=True,
                          text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, f"WHEELRAIL_FMI_FUZZ_SEED={SEED}\n{proc.stderr[-4000:]}"
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["examples"] == EXAMPLES
    statuses = summary["statuses"]
    for function, seen in statuses.items():
        assert set(seen) <= {"0", "1", "2", "3"}, (function, seen)
    assert statuses["fmi2DoStep"].get("0", 0) > 0 and statuses["fmi2DoStep"].get("3", 0) > 0, statuses
