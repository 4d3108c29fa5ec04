"""docs/promp.md: its Python blocks run top to bottom as written, and the docstring examples hold."""

import doctest
import re
from pathlib import Path

import motorbase.primitives.prodmp as prodmp_module
import motorbase.primitives.promp as promp_module

DOC = Path(__file__).resolve().parents[1] / "docs" / "promp.md"


def test_promp_doc_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert blocks
    namespace: dict = {}
    exec(compile("\n".join(blocks), str(DOC), "exec"), namespace)
    assert namespace["samples"].shape == (50, 100, 2)
    assert abs(namespace["new"].y[0] - (namespace["plan"].y[namespace["k"]] + 0.05)).max() < 1e-12


def test_docstring_examples():
    for module in (promp_module, prodmp_module):
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.attempted > 0 and result.failed == 0
