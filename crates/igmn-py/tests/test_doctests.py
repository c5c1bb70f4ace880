"""The examples in the package's docstrings run as written."""

import doctest

import igmn


def test_docstring_examples():
    result = doctest.testmod(igmn)
    assert result.attempted > 0 and result.failed == 0
