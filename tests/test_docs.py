"""Every ```python block in README.md and docs/*.md runs as written.

Blocks of one file share a namespace and run in order, in a temporary folder (files they
write land there). Docs use public names only: no ``motorbase.<...>._private`` imports and no
``obj._attribute`` access. New pages in docs/ are picked up automatically.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```", re.DOTALL | re.MULTILINE)
PRIVATE = re.compile(r"(?<![\w.])(?:motorbase(?:\.\w+)*\._\w+|\w+\._(?!_)\w+)")


def python_blocks(page: Path) -> list[str]:
    return BLOCK.findall(page.read_text(encoding="utf-8"))


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_python_blocks_run_in_order(page, tmp_path, monkeypatch):
    blocks = python_blocks(page)
    if not blocks:
        pytest.skip(f"{page.name} has no python blocks")
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": f"docs_{page.stem}"}
    for number, code in enumerate(blocks, start=1):
        try:
            exec(compile(code, f"{page.name} block {number}", "exec"), namespace)  # noqa: S102
        except ModuleNotFoundError as exc:
            pytest.skip(f"{page.name} block {number} needs {exc.name}")
        except Exception as exc:  # pragma: no cover - the failure message is the point
            raise AssertionError(f"{page.name}, python block {number} of {len(blocks)} fails: "
                                 f"{type(exc).__name__}: {exc}\n{code}") from exc
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_docs_use_public_names_only(page):
    for number, code in enumerate(python_blocks(page), start=1):
        found = PRIVATE.findall(code)
        assert not found, f"{page.name} block {number} uses private names {found}"


def test_pages_with_worked_examples():
    for name in ("periodic.md", "cartesian_dmp.md"):
        assert python_blocks(ROOT / "docs" / name), f"docs/{name} has no worked example"


INTERNAL_REFS = re.compile(r"D2\.2\.1|spec §|\bspec \d|\[DES\]|\[MEM|design notes|seed report|"
                           r"seed §|seed Fig|the seed's|the spec's")


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_docs_cite_papers_not_internal_documents(page):
    """References name a paper (author, year), never a document the reader does not have."""
    for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), start=1):
        assert not INTERNAL_REFS.search(line), f"{page.name}:{number}: {line.strip()}"


def test_cli_md_documents_every_command_and_option():
    """docs/cli.md names every command of ``motorbase`` and every ``--option`` of it."""
    typer = pytest.importorskip("typer")
    from motorbase.cli import app

    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    missing = []

    def walk(command, path):
        if hasattr(command, "commands"):
            for name, sub in command.commands.items():
                walk(sub, [*path, name])
            return
        name = " ".join(path)
        if f"motorbase {name}" not in text:
            missing.append(f"command 'motorbase {name}'")
        for param in command.params:
            for opt in param.opts:
                if opt.startswith("--") and opt not in text:
                    missing.append(f"option {opt} of 'motorbase {name}'")

    walk(typer.main.get_command(app), [])
    assert not missing, "docs/cli.md does not mention: " + "; ".join(missing)
