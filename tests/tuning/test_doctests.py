"""The Examples sections of the tuning modules (and of the plant conversion and the PID) run."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import relaytune.tuning

MODULES = sorted(
    [f"relaytune.tuning.{m.name}" for m in pkgutil.iter_modules(relaytune.tuning.__path__)]
    + ["relaytune.plants.convert", "relaytune.relay.pid"]
)


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
