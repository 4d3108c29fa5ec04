"""docs/limits.md: its Python blocks run top to bottom as written; the docstring example holds."""

import doctest
import re
from pathlib import Path

import pytest

import motorbase.core.limits as limits_module

DOC = Path(__file__).resolve().parents[1] / "docs" / "limits.md"


def test_limits_doc_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert blocks
    namespace: dict = {}
    exec(compile("\n".join(blocks), str(DOC), "exec"), namespace)
    assert namespace["check"].factor == pytest.approx(2.0, rel=1e-3)
    assert namespace["slow"].meta["time_scale"] == pytest.approx(2.0, rel=1e-2)
    assert namespace["limits"].check(namespace["slow"]).ok


def test_docstring_examples():
    result = doctest.testmod(limits_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
