"""The cache of fitted radiation models (:mod:`floating_body_node.core.radiation.cache`)."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from floating_body_node.core.radiation import RadiationFitOptions, cache


def assert_same_model(got, expected) -> None:
    """Assert that two radiation models are equal array for array, coupling for coupling."""
    for name in ("a", "b", "c", "added_mass_inf"):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name
        assert getattr(got, name).dtype == getattr(expected, name).dtype, name
    assert len(got.couplings) == len(expected.couplings)
    for g, e in zip(got.couplings, expected.couplings):
        for f in dataclasses.fields(e):
            value, wanted = getattr(g, f.name), getattr(e, f.name)
            if isinstance(wanted, np.ndarray):
                assert np.array_equal(value, wanted) and value.dtype == wanted.dtype, (e.i, e.j, f.name)
            else:
                assert value == wanted, (e.i, e.j, f.name)


@pytest.fixture(scope="module")
def stored(bundled_db, tmp_path_factory):
    """Fit the bundled database through an empty cache (a miss), then load it back (a hit)."""
    where = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(cache.CACHE_ENV, str(where))
        with warnings.catch_warnings():
            warnings.simplefilter("error", cache.RadiationCacheWarning)
            fitted = cache.fitted_radiation(bundled_db)          # the miss: fit_database's own result
            loaded = cache.fitted_radiation(bundled_db)          # the hit
    return where, fitted, loaded


@pytest.fixture()
def no_fit(monkeypatch, stored):
    """Count the fits asked for; each returns the stored model instead of fitting (seconds)."""
    calls = []

    def fake_fit(db, **kwargs):
        calls.append(db)
        return stored[1]

    monkeypatch.setattr(cache, "fit_database", fake_fit)
    return calls


def test_miss_then_hit_gives_the_same_model(stored, bundled_db):
    where, fitted, loaded = stored
    entries = list(where.iterdir())
    assert [p.name for p in entries] == [cache.cache_path(cache.cache_key(bundled_db), bundled_db.source).name]
    assert entries[0].name.startswith("crane_barge-radiation-")
    assert loaded is not fitted
    assert_same_model(loaded, fitted)
    # an independent view of the same system: its transfer matrices
    omega = np.linspace(0.1, 3.0, 50)
    assert np.array_equal(loaded.transfer(omega), fitted.transfer(omega))
    assert loaded.summary() == fitted.summary()


def test_a_hit_does_not_fit(stored, bundled_db, monkeypatch, no_fit):
    monkeypatch.setenv(cache.CACHE_ENV, str(stored[0]))
    assert_same_model(cache.fitted_radiation(bundled_db), stored[1])
    assert no_fit == []


def test_a_changed_database_misses(stored, bundled_db, tmp_path, monkeypatch, no_fit):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path))
    key = cache.cache_key(bundled_db)
    cache.save_radiation(stored[1], cache.cache_path(key, bundled_db.source), key)
    damping = bundled_db.radiation_damping.copy()
    damping[10, 2, 2] *= 1.0 + 1e-12
    changed = dataclasses.replace(bundled_db, radiation_damping=damping)
    assert cache.cache_key(changed) != cache.cache_key(bundled_db)
    cache.fitted_radiation(changed)
    assert no_fit == [changed]
    assert len(list(tmp_path.iterdir())) == 2            # a new entry beside the old one
    # an array the fit does not read keeps the entry
    excitation = bundled_db.excitation * 2.0
    assert cache.cache_key(dataclasses.replace(bundled_db, excitation=excitation)) == cache.cache_key(bundled_db)


def test_changed_fit_settings_miss(bundled_db):
    key = cache.cache_key(bundled_db)
    assert cache.cache_key(bundled_db, order=6) != key
    assert cache.cache_key(bundled_db, consistent_added_mass_inf=False) != key
    assert cache.cache_key(bundled_db, options=RadiationFitOptions(fit_max_nfev=401)) != key
    assert cache.cache_key(bundled_db, options=RadiationFitOptions()) == key


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other key", "other format", "missing array"])
def test_a_corrupt_entry_is_refitted_with_a_warning(stored, bundled_db, tmp_path, monkeypatch, no_fit, damage):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path))
    key = cache.cache_key(bundled_db)
    path = cache.cache_path(key, bundled_db.source)
    assert path.parent == tmp_path
    cache.save_radiation(stored[1], path, key)
    good = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not an npz at all")
    elif damage == "truncated":
        path.write_bytes(good[:len(good) // 2])
    else:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}
        if damage == "other key":
            arrays["key"] = np.array("0" * 64)
        elif damage == "other format":
            arrays["format_version"] = np.int64(cache.FORMAT_VERSION + 1)
        else:
            del arrays["poles"]
        with open(path, "wb") as stream:
            np.savez(stream, **arrays)
    with pytest.warns(cache.RadiationCacheWarning, match="ignored, fitting anew"):
        model = cache.fitted_radiation(bundled_db)
    assert len(no_fit) == 1
    assert_same_model(model, stored[1])
    assert path.read_bytes() == good                # the entry was written anew, whole
    assert [p.name for p in tmp_path.iterdir()] == [path.name]     # no temporary file left


def test_an_unwritable_cache_only_warns(stored, bundled_db, tmp_path, monkeypatch, no_fit):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setenv(cache.CACHE_ENV, str(blocker / "cache"))      # a directory that cannot be made
    with pytest.warns(cache.RadiationCacheWarning, match="cannot write"):
        model = cache.fitted_radiation(bundled_db)
    assert model is stored[1] and len(no_fit) == 1


def test_the_cache_directory_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "explicit"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_directory() == tmp_path / "explicit"
    monkeypatch.delenv(cache.CACHE_ENV)
    assert cache.cache_directory() == tmp_path / "xdg" / "floating_body_node"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_directory() == Path(tmp_path / "home" / ".cache" / "floating_body_node")


def test_an_entry_holds_no_python_objects(stored):
    (entry,) = stored[0].glob("crane_barge-*.npz")
    with np.load(entry, allow_pickle=False) as data:          # raises on an object array
        assert all(data[name].dtype.kind != "O" for name in data.files)
