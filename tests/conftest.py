"""Shared fixtures: headless plotting, explicit seeds, and the SPICE requirement in CI."""

from __future__ import annotations

import os
import shutil

import matplotlib as mpl
import pytest

mpl.use("Agg")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def rng():
    """A seeded generator; tests never use the global numpy RNG."""
    import numpy as np

    return np.random.default_rng(20261212)


@pytest.fixture(autouse=True)
def _ngspice_gate(request):
    """Tests marked ``spice`` skip without ngspice, except in CI, where a skip would hide a gap."""
    if request.node.get_closest_marker("spice") is None or shutil.which("ngspice"):
        return
    if os.environ.get("RELAYTUNE_REQUIRE_NGSPICE") == "1":
        pytest.fail("ngspice is required (RELAYTUNE_REQUIRE_NGSPICE=1) but not on PATH")
    pytest.skip("ngspice not installed (apt install ngspice)")
