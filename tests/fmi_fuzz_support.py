"""Running the FMI call fuzzer (tests/fmi_call_fuzz_driver.py) in a subprocess and reading its
summary: shared by the fuzz of the Python FMUs (tests/test_fmi_call_fuzz.py) and of the
standalone ones (tests/test_standalone_fuzz.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

DRIVER = Path(__file__).with_name("fmi_call_fuzz_driver.py")
#: The FMI 3.0 one (the standalone FMI 3.0 FMUs: tests/test_standalone_fmi3_fuzz.py).
DRIVER3 = Path(__file__).with_name("fmi3_call_fuzz_driver.py")
EXAMPLES = int(os.environ.get("WHEELRAIL_FMI_FUZZ_EXAMPLES", "50"))
#: A hang shows as a timeout: per example (the driver's faulthandler) and per process, both
#: before pytest's own (pyproject.toml), so that the failure shows the calls that hung.
EXAMPLE_TIMEOUT = 120.0  # [s]
PROCESS_TIMEOUT = 300.0  # [s]


def run_driver(config: dict[str, Any], folder: Path, driver: Path = DRIVER) -> subprocess.CompletedProcess:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "p.csv").write_text("x, z\n0, 0\n1, -1e-4\n2, 0\n")
    config = {"log": str(folder / "calls.log"), "csv": str(folder / "p.csv"), "example_timeout": EXAMPLE_TIMEOUT,
              **config}
    (folder / "config.json").write_text(json.dumps(config))
    try:  # the session's $WHEELRAIL_CACHE (tests/conftest.py) is inherited: the dynamic track's fits go there
        return subprocess.run([sys.executable, str(driver), str(folder / "config.json")], capture_output=True,
                              text=True, cwd=folder, timeout=PROCESS_TIMEOUT)
    except subprocess.TimeoutExpired as exc:
        return subprocess.CompletedProcess(exc.cmd, f"timeout after {PROCESS_TIMEOUT} s", exc.stdout or "",
                                           exc.stderr or "")


def explain(proc: subprocess.CompletedProcess, folder: Path, seed: int | None = None) -> str:
    log = folder / "calls.log"
    tail = "".join(log.read_text().splitlines(keepends=True)[-40:]) if log.is_file() else "(no log)"
    stderr = proc.stderr if isinstance(proc.stderr, str) else (proc.stderr or b"").decode()
    again = f"WHEELRAIL_FMI_FUZZ_SEED={seed} " if seed is not None else ""
    return (f"{again}exit {proc.returncode}\n--- last calls ({log}) ---\n{tail}\n--- stderr ---\n{stderr[-6000:]}")


def checked_statuses(proc: subprocess.CompletedProcess, folder: Path, seed: int,
                     do_step: str = "fmi2DoStep") -> dict[str, dict[str, int]]:
    """The statuses seen per FMI function of a fuzz run, after checking that the run ended well,
    ran every example and saw only documented statuses (0..3: OK, Warning, Discard, Error) and
    the interesting places (steps taken and steps refused with an error)."""
    assert proc.returncode == 0, explain(proc, folder, seed)
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["examples"] == EXAMPLES
    statuses = summary["statuses"]
    for function, seen in statuses.items():
        assert set(seen) <= {"0", "1", "2", "3"}, (function, seen)
    assert statuses[do_step].get("0", 0) > 0 and statuses[do_step].get("3", 0) > 0, statuses
    return statuses
