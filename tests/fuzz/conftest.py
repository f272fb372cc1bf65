"""Every test in this folder is a fuzz test (marker ``fuzz``; budget and profile in ``fuzz_strategies``)."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items):
    for item in items:
        if "/fuzz/" in str(item.fspath).replace("\\", "/"):
            item.add_marker(pytest.mark.fuzz)
