"""The examples in the docstrings of the reports layer and the figure style run as written."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import relaytune.reports

MODULES = ["relaytune._style", *sorted(
    m.name for m in pkgutil.iter_modules(relaytune.reports.__path__, "relaytune.reports."))]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
