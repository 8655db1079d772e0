"""The disk cache of the dynamic track's offset fits (wheelrail/model/fit_cache.py)."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import track_model
from track_model.multi_contact import OffsetFit, fit_offset_receptance
from track_model.params import TrackParams
from track_model.realisation import ReceptanceFit, fit_receptance
from wheelrail.model import fit_cache

P, V, XI, TOL = TrackParams(), 100.0, -2.5, 1e-4  # a cheap offset: 17 pole pairs, ~0.3 s


def _same(a: OffsetFit, b: OffsetFit) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a.to_arrays().values(), b.to_arrays().values()))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path))
    monkeypatch.delenv(fit_cache.FIT_CACHE_ENV, raising=False)
    return tmp_path / "fits"


def test_a_fit_is_stored_once_and_read_back_exactly(cache, monkeypatch):
    first = fit_cache.cached_fit(P, V, XI, TOL)
    files = list(cache.glob("offset-*.npz"))
    assert len(files) == 1
    assert _same(first, fit_offset_receptance(P, V, XI, TOL))
    calls = []
    monkeypatch.setattr(fit_cache, "fit_offset_receptance", lambda *a: calls.append(a))
    again = fit_cache.cached_fit(P, V, XI, TOL)  # from the file: no fitting
    assert calls == [] and _same(first, again) and again is not first


def test_the_key_follows_every_argument_and_the_code(cache):
    key = fit_cache.fit_key(P, V, XI, TOL)
    others = {fit_cache.fit_key(TrackParams(c=P.c * 1.01), V, XI, TOL), fit_cache.fit_key(P, 90.0, XI, TOL),
              fit_cache.fit_key(P, V, 2.5, TOL), fit_cache.fit_key(P, V, XI, 1e-5)}
    assert key not in others and len(others) == 4
    fit_cache._code_digest.cache_clear()
    assert fit_cache.fit_key(P, V, XI, TOL) == key  # deterministic


def test_the_code_digest_covers_every_module_the_fit_runs():
    """The track_model modules multi_contact.py imports, transitively, are all in the key."""
    folder = Path(track_model.__file__).parent
    seen, todo = set(), ["multi_contact.py"]
    while todo:
        name = todo.pop()
        seen.add(name)
        tree = ast.parse((folder / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
                dep = node.module.split(".")[0] + ".py"
                if dep not in seen:
                    todo.append(dep)
    assert seen <= set(fit_cache._FIT_SOURCES), seen - set(fit_cache._FIT_SOURCES)


@pytest.mark.parametrize("damage", [b"", b"not an npz", "truncate"])
def test_a_damaged_file_is_refitted_and_replaced(cache, damage):
    good = fit_cache.cached_fit(P, V, XI, TOL)
    (path,) = cache.glob("offset-*.npz")
    path.write_bytes(path.read_bytes()[:100] if damage == "truncate" else damage)
    again = fit_cache.cached_fit(P, V, XI, TOL)
    assert _same(good, again)
    assert _same(good, fit_cache._load(path))


def test_foreign_arrays_are_refused():
    good = fit_offset_receptance(P, V, XI, TOL).to_arrays()
    unstable = {**good, "poles": -good["poles"]}
    with pytest.raises(ValueError, match="stable OffsetFit"):
        OffsetFit.from_arrays(unstable)
    with pytest.raises(ValueError):
        OffsetFit.from_arrays({**good, "scalars": good["scalars"][:3]})
    self_fit = fit_receptance(P, V)  # the same arrays, with its own three scalars
    with pytest.raises(ValueError, match="stable OffsetFit"):
        OffsetFit.from_arrays(self_fit.to_arrays())
    back = ReceptanceFit.from_arrays(self_fit.to_arrays())
    assert (back.alpha0, back.omega_max, back.alpha_error) == (
        self_fit.alpha0, self_fit.omega_max, self_fit.alpha_error)
    assert np.array_equal(back.poles, self_fit.poles) and np.array_equal(back.residues, self_fit.residues)


def test_off_and_unwritable_folders_only_cost_the_refit(tmp_path, monkeypatch):
    monkeypatch.setenv(fit_cache.FIT_CACHE_ENV, "off")
    assert fit_cache.fit_cache_dir() is None
    assert _same(fit_cache.cached_fit(P, V, XI, TOL), fit_offset_receptance(P, V, XI, TOL))
    monkeypatch.delenv(fit_cache.FIT_CACHE_ENV)
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("WHEELRAIL_CACHE", str(blocker))
    assert _same(fit_cache.cached_fit(P, V, XI, TOL), fit_offset_receptance(P, V, XI, TOL))
