"""The disk cache of computed arrays (railcorr.cache): hits, misses, concurrency, eviction.

Every test writes under pytest's tmp_path (never the user's home)."""

import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np
import pytest

from railcorr import cache


@pytest.fixture(autouse=True)
def _isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("RAILCORR_CACHE_DIR", str(tmp_path / "default-cache"))
    monkeypatch.delenv("RAILCORR_CACHE_MAX_BYTES", raising=False)


def _arrays(seed=0):
    rng = np.random.default_rng(seed)
    return {"shapes": rng.standard_normal((50, 7)), "omega2": rng.random(7) * 1e8,
            "families": np.array(["vertical", "longitudinal"]), "count": np.array(3, dtype=np.int64)}


def test_hit_is_bit_identical_and_compute_runs_once(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return _arrays()

    key = {"model": {"span_count": 8, "young_modulus_pa": 210e9}, "fmax_hz": 2000.0}
    first = cache.cached_arrays("test", key, compute, cache_dir=tmp_path)
    second = cache.cached_arrays("test", key, compute, cache_dir=tmp_path)
    assert len(calls) == 1
    ref = _arrays()
    assert set(second) == set(ref)
    for name, arr in ref.items():
        assert second[name].dtype == arr.dtype and second[name].shape == arr.shape
        assert second[name].tobytes() == arr.tobytes()  # bit-identical, not just close
        assert first[name].tobytes() == arr.tobytes()
    assert len(list((tmp_path / "test").glob("*.npz"))) == 1


def test_any_key_change_misses(tmp_path, monkeypatch):
    calls = []

    def compute():
        calls.append(1)
        return _arrays(len(calls))

    base = {"model": {"span_count": 8, "young_modulus_pa": 210e9, "longitudinal": "type-I"}, "fmax_hz": 2000.0}
    cache.cached_arrays("test", base, compute, cache_dir=tmp_path)
    variants = [
        {**base, "fmax_hz": 2000.0000000001},  # the smallest float change is another key
        {**base, "model": {**base["model"], "longitudinal": "type-II"}},
        {**base, "model": {**base["model"], "span_count": 9}},
        {**base, "extra": None},
    ]
    for v in variants:
        cache.cached_arrays("test", v, compute, cache_dir=tmp_path)
    assert len(calls) == 1 + len(variants)
    # the same key in another order is the same entry
    cache.cached_arrays("test", dict(reversed(list(base.items()))), compute, cache_dir=tmp_path)
    assert len(calls) == 1 + len(variants)
    # another solver version is another entry
    import railcorr

    monkeypatch.setattr(railcorr, "__version__", railcorr.__version__ + "+test")
    cache.cached_arrays("test", base, compute, cache_dir=tmp_path)
    assert len(calls) == 2 + len(variants)


def test_default_dir_from_environment(tmp_path, monkeypatch):
    cache.cached_arrays("test", {"a": 1}, _arrays)
    assert list((tmp_path / "default-cache" / "test").glob("*.npz"))
    monkeypatch.delenv("RAILCORR_CACHE_DIR")
    monkeypatch.setenv("RAILCORR_DATA_DIR", str(tmp_path / "data"))
    assert cache.default_cache_dir() == tmp_path / "data" / "modal-cache"


def test_corrupt_entry_is_a_miss(tmp_path):
    cache.cached_arrays("test", {"a": 1}, _arrays, cache_dir=tmp_path)
    (entry,) = (tmp_path / "test").glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])  # truncated, as after a crash
    calls = []
    out = cache.cached_arrays("test", {"a": 1}, lambda: calls.append(1) or _arrays(), cache_dir=tmp_path)
    assert calls == [1] and out["shapes"].tobytes() == _arrays()["shapes"].tobytes()


def _worker(root, counter, barrier, queue):
    barrier.wait()

    def compute():
        with open(counter, "a") as fh:
            fh.write("x")
        time.sleep(0.3)  # long enough that the others ask while it computes
        return _arrays()

    out = cache.cached_arrays("conc", {"k": 1}, compute, cache_dir=Path(root))
    queue.put(out["shapes"].tobytes() == _arrays()["shapes"].tobytes())


def test_concurrent_processes_compute_once(tmp_path):
    ctx = mp.get_context("fork")
    counter = tmp_path / "computed"
    barrier = ctx.Barrier(4)
    queue = ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(str(tmp_path / "c"), str(counter), barrier, queue)) for _ in range(4)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(60)
    assert all(p.exitcode == 0 for p in procs)
    assert results == [True] * 4
    assert counter.read_text() == "x"  # one computation for four processes
    # no temporary file left behind
    assert [p.name for p in (tmp_path / "c" / "conc").iterdir() if p.name.startswith(".tmp")] == []


def test_lru_eviction(tmp_path, monkeypatch):
    one = cache.cached_arrays("ev", {"i": 0}, _arrays, cache_dir=tmp_path)
    size = next((tmp_path / "ev").glob("*.npz")).stat().st_size
    # room for two entries, not three
    monkeypatch.setenv("RAILCORR_CACHE_MAX_BYTES", str(int(2.5 * size)))
    cache.cached_arrays("ev", {"i": 1}, _arrays, cache_dir=tmp_path)
    files = {p: p.stat().st_mtime for p in (tmp_path / "ev").glob("*.npz")}
    old = time.time() - 100
    for k, p in enumerate(sorted(files, key=files.get)):
        os.utime(p, (old + k, old + k))
    # use entry 0 again: it becomes the most recent, so entry 1 goes
    calls = []
    cache.cached_arrays("ev", {"i": 0}, lambda: calls.append(0) or _arrays(), cache_dir=tmp_path)
    assert calls == []
    cache.cached_arrays("ev", {"i": 2}, _arrays, cache_dir=tmp_path)
    assert len(list((tmp_path / "ev").glob("*.npz"))) == 2
    cache.cached_arrays("ev", {"i": 0}, lambda: calls.append(0) or _arrays(), cache_dir=tmp_path)
    assert calls == []  # 0 kept
    cache.cached_arrays("ev", {"i": 1}, lambda: calls.append(1) or _arrays(), cache_dir=tmp_path)
    assert calls == [1]  # 1 was evicted
    assert one["shapes"].shape == (50, 7)


def test_zero_limit_turns_the_cache_off_and_clear(tmp_path, monkeypatch):
    cache.cached_arrays("a", {"i": 0}, _arrays, cache_dir=tmp_path)
    cache.cached_arrays("b", {"i": 0}, _arrays, cache_dir=tmp_path)
    assert cache.clear("a", cache_dir=tmp_path) == 1
    assert not list((tmp_path / "a").glob("*.npz")) and list((tmp_path / "b").glob("*.npz"))
    assert cache.clear(cache_dir=tmp_path) == 1
    monkeypatch.setenv("RAILCORR_CACHE_MAX_BYTES", "0")
    cache.cached_arrays("a", {"i": 0}, _arrays, cache_dir=tmp_path)
    assert not list((tmp_path / "a").glob("*.npz"))


def test_bad_input():
    with pytest.raises(ValueError, match="namespace"):
        cache.cached_arrays("../x", {}, _arrays)
    with pytest.raises(TypeError, match="object arrays"):
        cache.cached_arrays("t", {}, lambda: {"o": np.array([{}], dtype=object)})
    with pytest.raises(TypeError, match="cache key"):
        cache.cached_arrays("t", {"f": object()}, _arrays)
