"""Fixtures of the reports tests: one demo run and one small analysis, shared (they cost seconds)."""

from __future__ import annotations

import io

import pytest

from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment

#: the small test plant: balanced lag and dead time, closed forms known
PLANT = FOPDT(gain=1.0, time_constant=2.0, dead_time=1.0)


@pytest.fixture(scope="session")
def demo(tmp_path_factory):
    """The demo run end to end (progress off) into a temporary directory."""
    from relaytune.reports import run_demo

    out = tmp_path_factory.mktemp("demo")
    stream = io.StringIO()
    res = run_demo(out, seed=0, progress=False, stream=stream)
    return res, stream.getvalue()


@pytest.fixture(scope="session")
def small_experiment():
    """Noise-free ideal-relay experiment on PLANT (exact switching)."""
    return simulate_relay_experiment(PLANT, Relay(amplitude=1.0), dt=0.005, duration=60.0)


@pytest.fixture(scope="session")
def small_analysis(small_experiment):
    """A cheap analysis of the small experiment with the true plant known."""
    from relaytune.reports import analyze_experiment

    return analyze_experiment(small_experiment.to_recording(), gain=1.0, true_plant=PLANT,
                              methods=("df", "exact", "harmonic", "df-thesis", "ml"),
                              rules=("simc", "zn"))

