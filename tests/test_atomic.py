"""wheelrail.atomic: the one atomic write (fsync, umask-respecting, the umask never touched),
the atomic folder publish, and the one cache root."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from wheelrail import atomic
from wheelrail.atomic import atomic_path, atomic_write_bytes, cache_root, publish_folder

ROOT = Path(__file__).resolve().parents[1]


def _run(script: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_modes_follow_the_umask_which_is_never_read_or_set(tmp_path, mask):
    run = _run(f"""
        import os
        from wheelrail.atomic import atomic_path, atomic_write_bytes, publish_folder
        os.umask({mask:#o})
        def refuse(*args):
            raise AssertionError("os.umask called")
        os.umask = refuse
        atomic_write_bytes("plain", b"x")
        with atomic_path("exe", mode=0o777) as tmp:
            tmp.write_bytes(b"y")
        publish_folder("folder", lambda tmp: (tmp / "f").write_bytes(b"z"))
        print(*(oct(os.stat(p).st_mode & 0o777) for p in ("plain", "exe", "folder", "folder/f")))
        """, tmp_path)
    assert run.returncode == 0, run.stderr
    plain, exe, folder, inner = run.stdout.split()
    assert (plain, exe, folder, inner) == tuple(oct(m & ~mask) for m in (0o666, 0o777, 0o777, 0o666))


def test_the_umask_is_untouched_in_process(tmp_path, monkeypatch):
    def refuse(*args):
        raise AssertionError("os.umask called")

    monkeypatch.setattr(os, "umask", refuse)
    atomic_write_bytes(tmp_path / "a", b"1")
    assert (tmp_path / "a").read_bytes() == b"1"


def test_a_killed_writer_leaves_the_old_file(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    run = _run(f"""
        import os, signal
        from wheelrail.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"new, half wri")
                f.flush()
                os.kill(os.getpid(), signal.SIGKILL)
        """, tmp_path)
    assert run.returncode == -signal.SIGKILL
    assert target.read_bytes() == b"old"
    leftovers = [p.name for p in tmp_path.iterdir() if p != target]
    assert len(leftovers) == 1 and leftovers[0].startswith(".data.bin.")  # what remove_stale clears
    atomic.remove_stale(tmp_path, (".data.bin.*",))
    assert list(tmp_path.iterdir()) == [target]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"new")
            raise RuntimeError("writer failed")
    assert list(tmp_path.iterdir()) == [target] and target.read_bytes() == b"old"


def test_the_write_is_fsynced_before_the_rename(tmp_path, monkeypatch):
    synced, replaced = [], []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(os.readlink(f"/proc/self/fd/{fd}")), real_fsync(fd)))
    monkeypatch.setattr(os, "replace", lambda a, b: (replaced.append(len(synced)), real_replace(a, b)))
    atomic_write_bytes(tmp_path / "f", b"data")
    assert replaced == [1] and Path(synced[0]).name.startswith(".f.")  # the temporary, before os.replace
    assert synced[1:] == [str(tmp_path)]  # then the folder that holds the new name


def test_a_published_folder_is_never_replaced(tmp_path):
    target = tmp_path / "build"
    assert publish_folder(target, lambda tmp: (tmp / "a").write_text("first"))
    assert not publish_folder(target, lambda tmp: (tmp / "a").write_text("second"))
    assert (target / "a").read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["build"]


def test_concurrent_publishers_all_get_one_complete_folder(tmp_path):
    target = tmp_path / "build"
    barrier = threading.Barrier(6)
    won: list[bool] = []

    def build(tmp: Path) -> None:
        barrier.wait()  # every publisher builds before any renames
        (tmp / "who").write_text(threading.current_thread().name)

    threads = [threading.Thread(target=lambda: won.append(publish_folder(target, build)), name=f"t{i}")
               for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(won) == [False] * 5 + [True]
    assert (target / "who").read_text().startswith("t")
    assert [p.name for p in tmp_path.iterdir()] == ["build"]  # the losers' folders are gone


def test_a_failed_build_publishes_nothing(tmp_path):
    def build(tmp: Path) -> None:
        (tmp / "half").write_text("x")
        raise RuntimeError("build failed")

    with pytest.raises(RuntimeError):
        publish_folder(tmp_path / "build", build)
    assert list(tmp_path.iterdir()) == []


def test_one_cache_root_for_fmus_and_fits(tmp_path, monkeypatch):
    from wheelrail.host.cache import default_fmu_cache
    from wheelrail.model.fit_cache import fit_cache_dir

    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "mine"))
    assert cache_root() == tmp_path / "mine"
    assert (default_fmu_cache().parent, fit_cache_dir().parent) == (cache_root(), cache_root())
    monkeypatch.delenv("WHEELRAIL_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_fmu_cache() == tmp_path / "xdg" / "wheelrail" / "fmus"
    assert fit_cache_dir() == tmp_path / "xdg" / "wheelrail" / "fits"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_root() == tmp_path / "home" / ".cache" / "wheelrail"
