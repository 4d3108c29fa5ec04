"""``motorbase db`` at fleet scale: a PostgreSQL URL as --db, LeRobot v3 export/import, builds
on Dask, bad options."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("typer")
from typer.testing import CliRunner

from motorbase import cli
from motorbase.database import MotionStore
from motorbase.scenarios import discovery

runner = CliRunner()


def invoke(*args):
    return runner.invoke(cli.app, [str(a) for a in args])


@pytest.fixture(scope="module")
def demo_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    files = []
    for k, demo in enumerate(discovery.make_demonstrations(discovery.SMALL_CONFIG)[0]):
        files.append(folder / f"demo{k}.npz")
        demo.to_npz(files[-1])
    return files


def test_import_build_export_and_reimport_on_either_backend(store_url, demo_files, tmp_path):
    res = invoke("db", "import", *demo_files, "--db", store_url)
    assert res.exit_code == 0, res.output
    res = invoke("db", "build", "--db", store_url, "--epsilon", 0.05, "--chunk-frames", 500)
    assert res.exit_code == 0 and "built index 'default'" in res.stdout, res.output
    res = invoke("db", "info", "--db", store_url)
    assert res.exit_code == 0 and "indexes" in res.stdout, res.output
    res = invoke("db", "export", tmp_path / "ds", "--db", store_url, "--format", "lerobot-v3")
    assert res.exit_code == 0 and f"exported {len(demo_files)} episode(s)" in res.stdout
    back = tmp_path / "back.db"
    res = invoke("db", "import", tmp_path / "ds", "--format", "lerobot-v3", "--db", back)
    assert res.exit_code == 0 and f"imported {len(demo_files)} episode(s)" in res.stdout
    with MotionStore(store_url) as a, MotionStore(str(back)) as b:
        assert [a.get_clip(c.id) for c in a.clips()] == [b.get_clip(c.id) for c in b.clips()]
        assert a.stale_indexes() == []


def test_build_on_a_local_dask_cluster_equals_the_serial_build(demo_files, tmp_path):
    pytest.importorskip("distributed")
    db = tmp_path / "d.db"
    assert invoke("db", "import", *demo_files, "--db", db).exit_code == 0
    assert invoke("db", "build", "--db", db, "--name", "serial").exit_code == 0
    res = invoke("db", "build", "--db", db, "--name", "dask", "--engine", "dask",
                 "--workers", 2, "--chunk-frames", 300)
    assert res.exit_code == 0, res.output
    with MotionStore(str(db)) as store:
        a, b = store.load_index("serial").tree, store.load_index("dask").tree
        for key, arr in a.to_arrays().items():
            assert np.array_equal(arr, b.to_arrays()[key]), key


def test_bad_fleet_options(demo_files, tmp_path):
    db = tmp_path / "e.db"
    assert invoke("db", "import", *demo_files[:2], "--db", db).exit_code == 0
    for args, message in (
            (("db", "build", "--db", db, "--engine", "ray"), "unknown --engine"),
            (("db", "export", tmp_path / "x", "--db", db, "--format", "rlds"), "unknown --format"),
            (("db", "import", *demo_files[:2], "--db", db, "--format", "lerobot-v3"),
             "one data set folder"),
            (("db", "info", "--db", "mysql://u@h/d"), "unknown store URL")):
        res = invoke(*args)
        assert res.exit_code == 2, res.output
        assert message in res.stderr, res.stderr
