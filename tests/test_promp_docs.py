"""The ProMP / ProDMP docstring examples hold (docs/promp.md itself runs in tests/test_docs.py)."""

import doctest

import motorbase.primitives.prodmp as prodmp_module
import motorbase.primitives.promp as promp_module


def test_docstring_examples():
    for module in (promp_module, prodmp_module):
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.attempted > 0 and result.failed == 0
