"""Rebuild the examples gallery: run every examples/*.py, write thumbnails, update index.md.

Usage (from the repository root, with motorbase installed)::

    python docs/make_gallery.py

Each script runs in a temporary folder with matplotlib's Agg backend; its ``plot_<name>.png``
is shrunk to at most 320 x 240 pixels (64 colours, a few kB) as ``docs/img/<name>.png``, and
the table between the gallery markers of ``docs/index.md`` is written again from the
scripts' first docstring lines. ``tests/test_examples.py`` checks that the gallery is current.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- gallery start -->", "<!-- gallery end -->"


def gallery_rows(examples: list[Path]) -> str:
    """The markdown table of the gallery: thumbnail, script link and its one-line summary."""
    lines = ["| figure | script and what it shows |", "|---|---|"]
    for p in examples:
        doc = (ast.get_docstring(ast.parse(p.read_text())) or p.stem).splitlines()[0]
        lines.append(f"| [![{p.stem}](img/{p.stem}.png)](../examples/{p.name}) | "
                     f"[`{p.name}`](../examples/{p.name}): {doc} |")
    return "\n".join(lines)


def main() -> None:
    from PIL import Image

    examples = sorted((ROOT / "examples").glob("*.py"))
    env = {**os.environ, "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    for script in examples:
        with tempfile.TemporaryDirectory() as folder:
            subprocess.run([sys.executable, str(script)], cwd=folder, env=env, check=True,
                           stdout=subprocess.DEVNULL)
            image = Image.open(Path(folder) / f"{script.stem}.png").convert("RGB")
            image.thumbnail((320, 240))
            image.quantize(colors=64).save(ROOT / "docs" / "img" / f"{script.stem}.png",
                                           optimize=True)
        print(f"thumbnail of {script.name}")
    index = ROOT / "docs" / "index.md"
    text = index.read_text()
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    index.write_text(f"{head}{START}\n{gallery_rows(examples)}\n{END}{tail}")
    print(f"gallery of {len(examples)} examples written to {index}")


if __name__ == "__main__":
    main()
