"""Interrupts and kills (issue 11, point 3), each in a fresh process.

* Ctrl-C during an FMU run is "interrupted", exit 130, never an FMU error or a crash, and
  leaves no output files: the FMU backend defers SIGINT to the next communication point.
* Ctrl-C while the command is still starting prints no traceback.
* A killed ``wheelrail build`` leaves the old FMU or none, never a partial one, and the next
  build clears what the killed one left.

"Provably still running" is read off the process itself: the progress bar (shown after 1 s)
is on stderr before the signal is sent.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "wheelrail.cli"]


class Process:
    """A CLI process whose stderr is collected while it runs."""

    def __init__(self, args: list[str], cwd: Path, env: dict | None = None) -> None:
        self.proc = subprocess.Popen(CLI + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     env={**os.environ, **(env or {})})
        self.err = bytearray()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for chunk in iter(lambda: self.proc.stderr.read1(4096), b""):
            self.err += chunk

    def wait_for(self, text: bytes, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.err:
            assert self.proc.poll() is None, f"ended early: {self.err.decode(errors='replace')}"
            assert time.monotonic() < deadline, f"no {text!r} after {timeout} s: {self.err.decode(errors='replace')}"
            time.sleep(0.05)

    def finish(self, timeout: float = 60.0) -> tuple[int, str]:
        code = self.proc.wait(timeout=timeout)
        self._reader.join(timeout=5)
        return code, self.err.decode(errors="replace")


def test_ctrl_c_during_an_fmu_run_is_an_interrupt(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    p = Process(["run", "paper-fig8c", "--tend", "100", "--backend", "fmu", "--fmu-dir", str(fmu_dir),
                 "--out", str(out)], tmp_path)
    p.wait_for(b"step", timeout=120)  # the progress bar: stepping through the FMUs
    p.proc.send_signal(signal.SIGINT)
    code, err = p.finish()
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "wheelrail: interrupted"
    assert "Traceback" not in err and "FMUError" not in err and "Fatal" not in err
    assert not out.exists()


@pytest.fixture(scope="module")
def interpreter_start() -> float:
    """Seconds a bare interpreter takes to start (site imports included), measured here: a
    Ctrl-C before that lands in CPython's own start-up, which no package can catch."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.perf_counter() - start


@pytest.mark.parametrize("delay", [0.02, 0.1, 0.25, 0.6])
def test_ctrl_c_while_starting_prints_no_traceback(delay: float, interpreter_start: float, tmp_path: Path) -> None:
    p = Process(["run", "paper-fig8c", "--tend", "100", "--backend", "direct", "--out", str(tmp_path / "o")],
                tmp_path)
    time.sleep(1.2 * interpreter_start + delay)  # past the interpreter's start, into wheelrail's
    p.proc.send_signal(signal.SIGINT)
    code, err = p.finish()
    assert code in (130, -signal.SIGINT), (code, err)  # -SIGINT: before Python's own handler existed
    assert "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


def _valid_fmu(path: Path) -> bool:
    with zipfile.ZipFile(path) as z:
        if z.testzip() is not None:
            return False
        xml = z.read("modelDescription.xml")
    return b'unit="N"' in xml and b"<Build " in xml  # completed: units and the build record


@pytest.mark.parametrize("after", [0.4, 1.0, 1.8, 2.6])
def test_a_killed_build_leaves_no_partial_fmu(after: float, tmp_path: Path) -> None:
    out = tmp_path / "fmus"
    p = Process(["build", "--out", str(out)], tmp_path)
    time.sleep(after)
    p.proc.kill()
    p.finish()
    for fmu in out.glob("*.fmu") if out.exists() else []:
        assert _valid_fmu(fmu), fmu
    assert not list(out.glob("*.tmp")) if out.exists() else True
    # the next build clears the killed one's temporaries and writes both
    code, err = Process(["build", "--out", str(out)], tmp_path).finish(timeout=300)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["Track.fmu", "Vehicle.fmu"]
    assert all(_valid_fmu(f) for f in out.glob("*.fmu"))


#: When the Ctrl-C comes: (what the verbose log must have said first, then seconds more).  The
#: log lines mark the phases whatever the machine's load (a fixed delay from the process's
#: start can fall into the interpreter's own start on a loaded machine).
SWEEP_MOMENTS = {
    "cluster-starting": (b"cases, 0 already done", 0.0),  # SIGINT blocked in the workers' start
    "cases-running": (b"local cluster:", 0.3),
    "cases-finishing": (b"local cluster:", 2.5),
}


@pytest.mark.parametrize("moment", list(SWEEP_MOMENTS))
def test_ctrl_c_at_any_moment_of_a_sweep_is_an_interrupt(moment: str, tmp_path: Path) -> None:
    """While the cluster starts (SIGINT blocked in the workers' start, held pending in the
    client), while cases run, or as they finish: always exit 130, never a lost interrupt."""
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scenario = "paper-fig8c"\nbackend = "direct"\ntend = 4.0\n'
                     '[grid]\nv = [40.0, 60.0, 80.0, 100.0]\n')
    p = Process(["-v", "sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "2", "--no-progress"],
                tmp_path)
    marker, delay = SWEEP_MOMENTS[moment]
    p.wait_for(marker, timeout=240)
    time.sleep(delay)
    assert p.proc.poll() is None, p.err.decode()
    p.proc.send_signal(signal.SIGINT)
    code, err = p.finish(timeout=60)
    assert code == 130, err
    assert "Traceback" not in err
