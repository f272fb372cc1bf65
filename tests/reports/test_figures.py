"""The figures contain the data they claim to show."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.reports import figures as F


def _line(fig, label):
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, [ln.get_label() for ax in fig.axes for ln in ax.get_lines()]
    return lines[0]


def test_nyquist_true_plant_line_is_the_plant_frequency_response(demo):
    a = demo[0].analysis
    fig = F.plot_nyquist(a)
    ln = _line(fig, F.TRUE_LABEL)
    w = F.nyquist_frequencies(a)
    # the circuit is eight RC lags: G(jw) = prod 1/(j w RC + 1), written out independently
    g = np.prod([1.0 / (1j * w * tc + 1.0) for tc in a.true_plant.time_constants], axis=0)
    np.testing.assert_allclose(ln.get_xdata(), g.real, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ln.get_ydata(), g.imag, rtol=0, atol=1e-12)


def test_nyquist_marks_minus_one_over_the_hysteresis_df(demo):
    control = pytest.importorskip("control")
    a = demo[0].analysis
    lc = a.limit_cycle
    n = control.relay_hysteresis_nonlinearity(lc.relay_amplitude, lc.hysteresis).describing_function(
        lc.amplitude)
    p = -1.0 / complex(n)
    ln = _line(F.plot_nyquist(a), "measured -1/N(a)")
    assert ln.get_xdata()[0] == pytest.approx(p.real, rel=1e-9)
    assert ln.get_ydata()[0] == pytest.approx(p.imag, rel=1e-9)
    assert p.imag < 0  # hysteresis moves the point below the real axis


def test_nyquist_has_every_identified_model(demo):
    a = demo[0].analysis
    fig = F.plot_nyquist(a)
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    for method, res in a.successful_identifications().items():
        if method != "auto":
            assert any(lb.startswith(f"{method}: ") for lb in labels)
            ln = next(ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith(f"{method}: "))
            g = res.model.frequency_response(F.nyquist_frequencies(a))
            np.testing.assert_allclose(ln.get_xdata(), g.real, atol=1e-12)


def test_step_figure_true_plant_line_is_the_fopdt_step(small_analysis):
    fig = F.plot_steps(small_analysis)
    ln = _line(fig, F.TRUE_LABEL)
    t, y = np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())
    ref = np.where(t >= 1.0, 1.0 - np.exp(-(t - 1.0) / 2.0), 0.0)  # K=1, T1=2, D=1
    np.testing.assert_allclose(y, ref, atol=2e-3)


def test_waveform_figure_shows_the_folded_cycle(small_analysis):
    lc = small_analysis.limit_cycle
    ln = _line(F.plot_waveforms(small_analysis), "measured (folded)")
    np.testing.assert_allclose(ln.get_xdata(), lc.waveform.phase * lc.period)
    np.testing.assert_allclose(ln.get_ydata(), lc.waveform.y)  # operating point y0 = 0
    # the true plant's predicted cycle peaks at the exact amplitude K h (1 - e^{-D/T1})
    true = next(x for x in F.plot_waveforms(small_analysis).axes[0].get_lines()
            if x.get_label().startswith(F.TRUE_LABEL))
    # (sampled on 512 points per period: the kinked peak is missed by at most a slope x step)
    assert np.max(true.get_ydata()) == pytest.approx(1.0 - math.exp(-0.5), abs=3e-3)


def test_bode_true_plant_magnitude(small_analysis):
    fig = F.plot_bode(small_analysis)
    ln = _line(fig, F.TRUE_LABEL)
    w = F.bode_frequencies(small_analysis)
    np.testing.assert_allclose(ln.get_ydata(), 1.0 / np.sqrt(1.0 + (2.0 * w) ** 2), rtol=1e-12)


def test_closed_loop_figure_has_each_candidate_on_the_true_plant(small_analysis):
    fig = F.plot_closed_loop(small_analysis)
    cands = F.closed_loop_candidates(small_analysis)
    assert set(cands) == {"auto", "simc", "zn", "zn-relay"}
    ln = next(x for x in fig.axes[0].get_lines() if x.get_label() == "simc")  # setpoint, y
    resp = small_analysis.true["simc"].metrics.setpoint
    np.testing.assert_allclose(ln.get_ydata(), resp.y)
    # integral action: the setpoint response settles at the unit setpoint
    assert resp.y[-1] == pytest.approx(1.0, abs=1e-3)


def test_analysis_plot_returns_each_figure(small_analysis):
    from matplotlib.figure import Figure

    for kind in F.FIGURES:
        assert isinstance(small_analysis.plot(kind), Figure)
