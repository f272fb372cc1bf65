"""Every public .plot() of the package returns a matplotlib Figure and leaves pyplot empty."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import relaytune
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_limit_cycles, simulate_relay_experiment


def _classes_with_plot():
    """Every class of relaytune that defines a public ``plot`` method."""
    found = set()
    for mod in pkgutil.walk_packages(relaytune.__path__, "relaytune."):
        if mod.name.startswith("relaytune.cli"):
            continue
        try:
            module = importlib.import_module(mod.name)
        except ImportError:  # an extra that is not installed
            continue
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__ and "plot" in vars(cls):
                found.add(f"{cls.__module__}.{cls.__qualname__}")
    return found


@pytest.fixture(scope="module")
def results(small_analysis, tmp_path_factory):
    from relaytune.identification import predict_limit_cycle
    from relaytune.signals import measure_limit_cycle

    plant = FOPDT(1.0, 2.0, 1.0)
    exp = simulate_relay_experiment(plant, Relay(), dt=0.01, duration=40.0)
    tu = small_analysis.tunings["simc"]
    return {
        "relaytune.relay.experiment.RelayExperiment": lambda: exp.plot(),
        "relaytune.relay.summary.LimitCycleBatch": lambda: simulate_limit_cycles(
            [plant, FOPDT(1.0, 4.0, 1.0)], Relay(), rng=1).plot(),
        "relaytune.signals.limit_cycle.LimitCycle": lambda: measure_limit_cycle(
            exp.to_recording()).plot(),
        "relaytune.identification.result.Identification": lambda: small_analysis.identification.plot(),
        "relaytune.identification.forward.PredictedLimitCycle": lambda: predict_limit_cycle(
            plant, Relay(), period_guess=4.0).plot(),
        "relaytune.tuning.closed_loop.ClosedLoopResponse": lambda: tu.metrics.setpoint.plot(),
        "relaytune.tuning.closed_loop.ClosedLoopMetrics": lambda: tu.metrics.plot(),
        "relaytune.tuning.result.Tuning": lambda: tu.plot(),
        "relaytune.tuning.robustness.Margins": lambda: tu.margins.plot(plant, tu.pid),
        "relaytune.reports.analysis.Analysis": lambda: small_analysis.plot("nyquist"),
        "relaytune.hardware.session.Acquisition": lambda: _acquisition(tmp_path_factory),
    }


def _acquisition(tmp_path_factory):
    """A finished acquisition over a recorded file (what `acquire` returns)."""
    from relaytune.hardware.session import Acquisition, AcquisitionStatus
    from relaytune.io import write_experiment

    path = tmp_path_factory.mktemp("acq") / "run.csv"
    rec = simulate_relay_experiment(FOPDT(1.0, 5.0, 1.0), Relay(), dt=0.01, duration=40.0)
    data, side = write_experiment(rec.to_recording(), path)
    info = type("Info", (), {"board": "emulator"})()
    return Acquisition(path=data, sidecar=side, samples=rec.t.size, duration=float(rec.t[-1]),
                       stop_reason="converged", limit=None, message="converged", safe_state="ok",
                       converged=True, status=AcquisitionStatus(), lost_samples=0, info=info,
                       setup=None, cycles=8).plot()


def test_every_plot_method_is_covered_here(results):
    assert _classes_with_plot() == set(results)


def test_every_plot_returns_a_figure_and_registers_none_with_pyplot(results):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    plt.close("all")
    for name, make in results.items():
        fig = make()
        assert isinstance(fig, Figure), name
        assert fig.axes, name
        assert round(fig.dpi) == 150, name
        assert plt.get_fignums() == [], name  # nothing for a notebook to show a second time


def test_plot_into_given_axes_draws_there(small_analysis):
    from relaytune._style import new_figure

    fig = new_figure("wide")
    ax = fig.subplots()
    assert small_analysis.identification.plot(ax=ax) is fig
    assert ax.get_lines()
