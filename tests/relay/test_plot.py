"""Plots draw the data they are given."""

from __future__ import annotations

import numpy as np

from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment


def test_experiment_plot_draws_u_and_y():
    exp = simulate_relay_experiment(FOPDT(1.0, 1.0, 0.5), Relay(amplitude=2.0), duration=10.0)
    fig = exp.plot()
    lines = [line for ax in fig.axes for line in ax.get_lines()]
    ydata = [np.asarray(line.get_ydata()) for line in lines]
    assert any(np.array_equal(d, exp.y) for d in ydata)
    assert any(np.array_equal(d, exp.u) for d in ydata)
