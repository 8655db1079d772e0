"""The test set-up itself (tests/conftest.py, tests/seeds.py): the session's own cache, and
the seeds that are fixed in CI."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import seeds
from wheelrail.host.cache import default_fmu_cache
from wheelrail.model.fit_cache import fit_cache_dir


def test_the_session_cache_is_a_temporary_folder_subprocesses_inherit(tmp_path_factory) -> None:
    base = tmp_path_factory.getbasetemp().resolve()
    cache = Path(os.environ["WHEELRAIL_CACHE"]).resolve()
    assert cache.is_relative_to(base) and not cache.is_relative_to(Path.home() / ".cache")
    assert default_fmu_cache().resolve().is_relative_to(cache) and fit_cache_dir().resolve().is_relative_to(cache)
    seen = subprocess.run([sys.executable, "-c", "import os; print(os.environ['WHEELRAIL_CACHE'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert Path(seen).resolve() == cache


def test_fuzz_seeds_are_fixed_in_ci_and_replayable(monkeypatch) -> None:
    monkeypatch.setattr(seeds, "IN_CI", True)
    monkeypatch.delenv("SOME_SEED", raising=False)
    assert seeds.fuzz_seed("SOME_SEED") == seeds.CI_SEED == seeds.fuzz_seed("SOME_SEED")
    monkeypatch.setenv("SOME_SEED", "1234")  # a replay wins, in CI or not
    assert seeds.fuzz_seed("SOME_SEED") == 1234
    monkeypatch.setattr(seeds, "IN_CI", False)
    assert seeds.fuzz_seed("SOME_SEED") == 1234
    monkeypatch.delenv("SOME_SEED")
    assert len({seeds.fuzz_seed("SOME_SEED") for _ in range(8)}) > 1  # random locally


def test_the_hypothesis_profile_follows_ci() -> None:
    from hypothesis import settings

    assert settings.default.derandomize is seeds.IN_CI
