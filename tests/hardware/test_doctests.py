"""The Examples sections of the rig modules run as written."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["relaytune.hardware.protocol", "relaytune.hardware.recorder", "relaytune.hardware.host_loop",
           "relaytune.hardware.session",
           "relaytune.hardware.emulator", "relaytune.hardware.firmware", "relaytune.plants.stepper",
           "relaytune.tuning.export"]


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0 or name.endswith(("firmware", "emulator"))
