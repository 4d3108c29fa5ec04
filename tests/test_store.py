"""MotionStore, one suite for both backends: exact round trips, transactions, concurrent
writers and readers, killed writers, change notices, bad files.

Every test taking ``url`` runs on an SQLite file and on a fresh PostgreSQL database (the
session's throw-away server, see ``tests/conftest.py``; marked ``service``: skipped locally
without PostgreSQL, a failure in CI). Tests taking ``db`` are about SQLite files only.
"""

from __future__ import annotations

import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import Trajectory
from motorbase.database import MotionStore, _schema, build_index, frame_states
from motorbase.errors import ParameterError, SerializationError, TrajectoryError


def reach(seed: int, n_dims: int = 2, n_steps: int = 60, dt: float = 0.01) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = dt * np.arange(n_steps)
    s = t / t[-1]
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = rng.normal(size=n_dims) + np.outer(profile, rng.normal(size=n_dims))
    return Trajectory(t, y, meta={"name": f"reach{seed}", "units": "m", "seed": seed})


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


TABLES = ("store_meta", "clips", "frames", "groups", "group_members", "indexes", "index_clips",
          "index_arrays")


def content(url: str) -> str:
    """Every row of every table, as text, in key order (either backend)."""
    with MotionStore(url, readonly=True) as store:
        return "\n".join(f"{table}: {row!r}" for table in TABLES for row in
                         store._db.execute(f"SELECT * FROM {table} ORDER BY 1, 2").fetchall())


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return tmp_path / "motion.db"


@pytest.fixture
def url(store_url: str) -> str:
    """A location for a new store: an SQLite file or a PostgreSQL URL (conftest.py)."""
    return store_url


# ------------------------------------------------------------------ round trips
def test_round_trip_is_exact_and_survives_reopen(url):
    t = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.01, 0.02, 49)])  # non-uniform
    y = np.random.default_rng(2).normal(size=(50, 3))
    traj = Trajectory(t, y, meta={"name": "odd", "units": "rad", "tags": [1, 2]})
    with MotionStore(url) as store:
        cid = store.add_clip(traj, kind="demo", labels={"series": 2}, query=np.array([0.5, -1.0]))
        assert store.get_clip(cid) == traj  # t, y, yd, ydd and meta bit-exact
    with MotionStore(url) as store:
        back = store.get_clip(cid)
        assert back == traj and back.dt is None
        info = store.clip_info(cid)
        assert (info.name, info.kind, info.units, info.n_steps, info.n_dims) == ("odd", "demo",
                                                                                 "rad", 50, 3)
        assert info.labels == {"series": 2} and info.query == [0.5, -1.0] and info.dt is None
        assert store.count_frames() == 50 and store.count_frames("other") == 0
        assert store.schema_version == _schema.SCHEMA_VERSION


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 40), d=st.integers(1, 5), seed=st.integers(0, 10**6),
       scale=st.sampled_from([1e-300, 1e-8, 1.0, 1e12, 1e300]))
def test_round_trip_property(n, d, seed, scale):
    rng = np.random.default_rng(seed)
    traj = Trajectory(np.cumsum(rng.uniform(0.1, 1.0, n)), scale * rng.normal(size=(n, d)),
                      yd=scale * rng.normal(size=(n, d)), ydd=rng.normal(size=(n, d)))
    store = MotionStore(":memory:")
    assert store.get_clip(store.add_clip(traj)) == traj


def test_clips_listing_remove_and_unknown_ids(url):
    store = MotionStore(url)
    ids = store.add_clips([reach(i) for i in range(3)], kind="demonstration")
    store.add_clip(reach(9), kind="synthesized")
    assert [c.id for c in store.clips("demonstration")] == ids and len(store) == 4
    store.remove(ids[1])
    assert [c.id for c in store.clips()] == [ids[0], ids[2], ids[2] + 1]
    for bad in (ids[1], 999):
        with pytest.raises(ParameterError, match="no clip with id"):
            store.get_clip(bad)
    with pytest.raises(ParameterError, match="Trajectory"):
        store.add_clip(np.zeros((5, 2)))  # type: ignore[arg-type]


def test_groups_keep_synchronised_agents(url):
    store = MotionStore(url)
    gid, (a, b) = store.add_recording([reach(1), reach(2)], ["passer", "receiver"], name="hand1")
    (group,) = store.groups()
    assert group.id == gid and group.members == ((a, "passer"), (b, "receiver"))
    assert store.clip_info(b).groups == ((gid, "receiver"),)
    assert store.clip_info(a).name == "hand1/passer"
    before = store.count_clips()
    with pytest.raises(ParameterError, match="not in sync"):
        store.add_recording([reach(1, n_steps=60), reach(2, n_steps=61)], name="bad")
    assert store.count_clips() == before and len(store.groups()) == 1  # nothing half-written
    with pytest.raises(ParameterError, match="distinct roles"):
        store.add_group([a, b], ["x", "x"])


# ----------------------------------------------------------------- transactions
def test_exception_mid_batch_leaves_store_unchanged(url):
    store = MotionStore(url)
    store.add_clip(reach(0))
    before = content(url)
    with pytest.raises(ParameterError, match="JSON"):
        store.add_clips([reach(1), reach(2), reach(3)], labels=[{}, {}, {"bad": object()}])
    with pytest.raises(RuntimeError), store.transaction():
        store.add_clip(reach(4))
        store.add_clip(reach(5))
        raise RuntimeError("power cut")
    assert store.count_clips() == 1 and [c.name for c in store.clips()] == ["reach0"]
    store.close()
    assert content(url) == before


def test_nested_transaction_rolls_back_inner_block_only(url):
    store = MotionStore(url)
    with store.transaction():
        store.add_clip(reach(0))
        with pytest.raises(KeyError), store.transaction():
            store.add_clip(reach(1))
            raise KeyError("inner")
        store.add_clip(reach(2))
    assert [c.name for c in store.clips()] == ["reach0", "reach2"]


KILLED_IMPORT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import numpy as np
    from motorbase import Trajectory
    from motorbase.database import MotionStore
    store = MotionStore(sys.argv[1])
    t = np.linspace(0, 1, 200)
    with store.transaction():
        for i in range(100000):
            store.add_clip(Trajectory(t, np.c_[t, t * i]), f"partial{i}")
            if i == 20:
                Path(sys.argv[2]).write_text("halfway")
            if i > 20:
                time.sleep(0.01)
""")


def test_killed_import_leaves_no_partial_clip(url, tmp_path):
    with MotionStore(url) as store:
        store.add_clip(reach(0), "kept")
    flag = tmp_path / "flag"
    proc = subprocess.Popen([sys.executable, "-c", KILLED_IMPORT, url, str(flag)])
    try:
        deadline = time.monotonic() + 60
        while not flag.exists():
            assert proc.poll() is None, "import process ended early"
            assert time.monotonic() < deadline, "import process never got halfway"
            time.sleep(0.02)
        with MotionStore(url, readonly=True) as reader:  # a reader is not blocked meanwhile
            assert reader.count_clips() == 1
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    with MotionStore(url) as store:
        assert [c.name for c in store.clips()] == ["kept"]
        if store.backend == "sqlite":
            assert store._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert store.count_frames() == 60
        store.add_clip(reach(1), "after")  # still writable
        assert store.count_clips() == 2


def test_concurrent_reader_during_write(url):
    writer = MotionStore(url)
    first = writer.add_clip(reach(0))
    reader = MotionStore(url)
    ro = MotionStore(url, readonly=True)
    with writer.transaction():
        writer.add_clip(reach(1))
        writer.add_clip(reach(2))
        for r in (reader, ro):  # readers see the last committed state, without waiting
            assert r.count_clips() == 1
            assert r.get_clip(first) == reach(0)
    assert reader.count_clips() == 3 and ro.count_clips() == 3
    with pytest.raises(ParameterError, match="read-only"):
        ro.add_clip(reach(3))


# -------------------------------------------------------------------- bad files
def test_garbage_file_gives_clear_error_and_is_not_touched(tmp_path):
    bad = tmp_path / "garbage.db"
    bad.write_bytes(np.random.default_rng(0).bytes(5000))
    before = digest(bad)
    with pytest.raises(SerializationError, match="not a motorbase store"):
        MotionStore(bad)
    assert digest(bad) == before


def test_corrupted_pages_give_serialization_error(db):
    with MotionStore(db) as store:
        store.add_clips([reach(i, n_steps=400) for i in range(5)])
    data = bytearray(db.read_bytes())
    data[4096:] = b"\xa5" * (len(data) - 4096)  # every page after the first is garbage
    db.write_bytes(bytes(data))
    with pytest.raises(SerializationError, match="corrupt"), MotionStore(db) as store:
        store.clips()
        store.get_clip(1)


def test_other_sqlite_database_is_refused(tmp_path):
    other = tmp_path / "other.db"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE x (a)")
    con.commit()
    con.close()
    with pytest.raises(SerializationError, match="not a motorbase store"):
        MotionStore(other)


def test_store_from_newer_schema_is_refused_and_not_written(db):
    MotionStore(db).close()
    con = sqlite3.connect(db)
    con.execute(f"PRAGMA user_version = {_schema.SCHEMA_VERSION + 1}")
    con.close()
    before = digest(db)
    with pytest.raises(SerializationError, match="newer than this motorbase"):
        MotionStore(db)
    assert digest(db) == before
    with pytest.raises(ParameterError, match="read-only"):
        MotionStore(db.with_name("missing.db"), readonly=True)


# ----------------------------------------------------------------------- indexes
def test_index_round_trip_and_protection(url, monkeypatch):
    monkeypatch.setattr(_schema, "CHUNK_BYTES", 1000)  # force multi-chunk arrays
    store = MotionStore(url)
    ids = store.add_clips([reach(i) for i in range(4)])
    saved = build_index(store, "main", epsilon=0.05, max_depth=6)
    loaded = store.load_index("main")
    for key, arr in saved.tree.to_arrays().items():
        assert np.array_equal(arr, loaded.tree.to_arrays()[key]) and arr.dtype == \
            loaded.tree.to_arrays()[key].dtype
    for lv in range(loaded.graphs.n_levels):
        assert (loaded.graphs.counts[lv] != saved.graphs.counts[lv]).nnz == 0
    assert loaded.clip_ids == tuple(ids) and loaded.params["dt"] == pytest.approx(0.01)
    assert loaded.tree.params["max_depth"] == 6
    frames = frame_states(store.get_clips(ids))
    np.testing.assert_array_equal(loaded.scaler.transform(np.hstack(
        [reach(0).y, reach(0).yd])), frames.states[:60])
    assert store.indexes() == ["main"]
    with pytest.raises(ParameterError, match="used by index"):
        store.remove(ids[0])
    store.remove(ids[0], force=True)
    assert store.indexes() == []
    with pytest.raises(ParameterError, match="no index named 'main'"):
        store.load_index("main")


def test_index_protects_extra_clips_it_reads(url):
    # e.g. the partner clips of a paired database: not in the tree, but needed to load it
    store = MotionStore(url)
    ids = store.add_clips([reach(i) for i in range(4)])
    idx = build_index(store, "tree", clip_ids=ids[:2], epsilon=0.05, max_depth=4)
    store.save_index("paired", idx.tree, idx.graphs, {"dt": 0.01}, protect=[ids[3]])
    assert store.load_index("paired").clip_ids == tuple(ids[:2])   # still the tree's clips
    with pytest.raises(ParameterError, match=r"used by index\(es\) \['paired'\]"):
        store.remove(ids[3])
    store.remove(ids[2])                                  # used by no index: removed
    assert store.indexes() == ["paired", "tree"]
    with pytest.raises(ParameterError, match="not in this store"):
        store.save_index("bad", idx.tree, idx.graphs, protect=[ids[2]])
    with pytest.raises(ParameterError, match="protect must be clip ids"):
        store.save_index("bad", idx.tree, idx.graphs, protect=["x"])
    assert store.indexes() == ["paired", "tree"]          # nothing written by the failures
    store.remove(ids[3], force=True)
    assert store.indexes() == ["tree"]


def test_empty_store_and_mixed_dimensions_write_nothing(url):
    store = MotionStore(url)
    with pytest.raises(ParameterError, match="holds no clips"):
        build_index(store)
    assert store.count_frames() == 0 and store.clips() == []
    store.add_clip(reach(0, n_dims=2))
    store.add_clip(reach(1, n_dims=3))
    with pytest.raises(TrajectoryError, match="different dimension"):
        build_index(store)
    assert store.indexes() == []
    with pytest.raises(TrajectoryError, match="different sampling steps"):
        frame_states([reach(0), reach(1, dt=0.02)])


# ------------------------------------------------------------- PostgreSQL specifics
@pytest.mark.service
def test_postgres_schema_marks_and_foreign_databases(postgres_url, postgres_server):
    with MotionStore(postgres_url) as store:
        assert store.backend == "postgresql" and store.schema_version == _schema.SCHEMA_VERSION
        store._db.execute("UPDATE store_meta SET value = ? WHERE key = 'schema_version'",
                          (str(_schema.SCHEMA_VERSION + 1),))
    with pytest.raises(SerializationError, match="newer than this motorbase"):
        MotionStore(postgres_url)
    other = postgres_server.create_database(f"other_{os.getpid()}")
    import psycopg
    with psycopg.connect(other, autocommit=True) as conn:
        conn.execute("CREATE TABLE clips (a int)")
    with pytest.raises(SerializationError, match="not a motorbase store"):
        MotionStore(other)
    with pytest.raises(ParameterError, match="read-only"):
        MotionStore(postgres_server.create_database(f"empty_{os.getpid()}"), readonly=True)
    closed = f"postgresql://postgres@127.0.0.1:{postgres_server.port + 1}/none"
    with pytest.raises(SerializationError, match="cannot connect"):
        MotionStore(closed, timeout=2)
    with pytest.raises(ParameterError, match="unknown store URL"):
        MotionStore("mysql://x@y/z")


# --------------------------------------------------- concurrent writers and readers
def write_clips(url: str, worker: int, n: int, batch: int) -> None:
    """Writer process: ``n`` clips named ``w{worker}/{j}``, one transaction per ``batch``."""
    t = np.linspace(0.0, 1.0, 50)
    with MotionStore(url, timeout=120) as store:
        for i in range(0, n, batch):
            trajs = [Trajectory(t, np.c_[t * worker, t + j]) for j in range(i, i + batch)]
            store.add_clips(trajs, [f"w{worker}/{j}" for j in range(i, i + batch)])


def _writers(url: str, n_workers: int, n_clips: int, batch: int = 1) -> list:
    """Forked writer processes (no re-import of numpy/scipy: cheap on a shared CI machine)."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=write_clips, args=(url, w, n_clips, batch))
             for w in range(n_workers)]
    for p in procs:
        p.start()
    return procs


def _wait(procs: list, timeout: float = 300) -> list[int | None]:
    for p in procs:
        p.join(timeout)
    return [p.exitcode for p in procs]


def test_eight_writer_processes_give_every_clip_exactly_once(url):
    MotionStore(url).close()
    n = 6
    procs = _writers(url, 8, n)
    assert _wait(procs) == [0] * 8
    with MotionStore(url, readonly=True) as store:
        clips = store.clips()
        names = [c.name for c in clips]
        assert len(clips) == 8 * n and len(set(names)) == 8 * n
        assert set(names) == {f"w{w}/{j}" for w in range(8) for j in range(n)}
        t = np.linspace(0.0, 1.0, 50)
        for c in clips:                               # each clip's samples are its own
            w, j = (int(x) for x in c.name[1:].split("/"))
            np.testing.assert_array_equal(store.get_clip(c.id).y, np.c_[t * w, t + j])
        assert store.count_frames() == 8 * n * 50


def test_concurrent_reader_never_sees_a_partial_clip_or_batch(url):
    MotionStore(url).close()
    batch = 5
    (proc,) = _writers(url, 1, 200, batch)           # batches of 5 clips, one transaction each
    seen, checked = set(), 0
    try:
        with MotionStore(url, readonly=True) as reader:
            deadline = time.monotonic() + 60
            while proc.is_alive() and time.monotonic() < deadline:
                clips = reader.clips()
                assert len(clips) % batch == 0        # whole transactions only
                seen.add(len(clips))
                for c in clips[-batch:]:              # the newest clips have all their samples
                    back = reader.get_clip(c.id)
                    assert back.n_steps == c.n_steps == 50
                    checked += 1
    finally:
        _wait([proc], 120)
    assert proc.exitcode == 0 and checked > 0
    assert len(seen) >= 2, "the reader never ran while the writer was writing"


def test_builder_learns_of_new_clips_and_marks_its_index_stale(url):
    write_clips(url, 9, 3, 3)
    store = MotionStore(url)
    build_index(store, epsilon=0.05, max_depth=4)
    assert store.stale_indexes() == [] and store.wait_for_clips(3, timeout=0.05) == []
    last = store.revision()[1]
    (proc,) = _writers(url, 1, 2)                     # another process commits 2 clips
    new = store.wait_for_clips(last, timeout=120)
    assert new and new[0] == last + 1
    assert _wait([proc], 120) == [0]
    assert store.clips_after(last) == [last + 1, last + 2]
    assert store.stale_indexes() == ["default"]
    rebuilt = build_index(store, epsilon=0.05, max_depth=4)
    assert store.stale_indexes() == [] and len(rebuilt.clip_ids) == 5
    store.remove(last + 2, force=True)                # removing clips also changes the revision
    build_index(store, epsilon=0.05, max_depth=4)
    store.remove(last + 1, force=True)
    assert store.indexes() == []
