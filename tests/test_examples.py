"""Every script in examples/ runs as written, in a fresh folder, and writes its figure.

The scripts are run in this process (imports are shared, so the suite stays fast) with
matplotlib's Agg backend, each in its own temporary working directory; each must write
``plot_<name>.png``. New examples are picked up automatically.
"""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_there_is_a_gallery():
    assert len(EXAMPLES) >= 15


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_writes_its_figure(script, tmp_path, monkeypatch):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    try:
        runpy.run_path(str(script), run_name="__main__")
    except ModuleNotFoundError as exc:            # an optional extra that is not installed
        pytest.skip(f"{script.name} needs {exc.name}")
    finally:
        plt.close("all")
    figure = tmp_path / f"{script.stem}.png"
    assert figure.is_file(), f"{script.name} did not write {figure.name}"
    assert figure.read_bytes()[:8] == PNG_MAGIC and figure.stat().st_size > 5_000
    assert (script.read_text().lstrip().startswith('"""')), f"{script.name}: say what it shows"


def test_gallery_in_docs_index_is_current():
    """docs/index.md shows every example with a small thumbnail (python docs/make_gallery.py)."""
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("make_gallery", root / "docs" / "make_gallery.py")
    gallery = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gallery)
    index = (root / "docs" / "index.md").read_text()
    table = index.split(gallery.START)[1].split(gallery.END)[0].strip()
    assert table == gallery.gallery_rows(EXAMPLES), "run: python docs/make_gallery.py"
    for script in EXAMPLES:
        thumb = root / "docs" / "img" / f"{script.stem}.png"
        assert thumb.is_file() and thumb.stat().st_size < 60_000, thumb
