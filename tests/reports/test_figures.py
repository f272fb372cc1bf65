"""The figures contain the data they claim to show, and their geometry is what a reader needs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from relaytune.reports import figures as F
from relaytune.reports._figure_common import measured_harmonics

K, T1, D = 1.0, 2.0, 1.0  # the small analysis' plant (tests/reports/conftest.py)


def _gid(fig, gid, ax=None):
    axes = fig.axes if ax is None else [ax]
    lines = [ln for a in axes for ln in a.get_lines() if ln.get_gid() == gid]
    assert lines, sorted({str(ln.get_gid()) for a in axes for ln in a.get_lines()})
    return lines[0]


def _fopdt_phase_deg(w):
    """Unwrapped phase of K e^{-Ds}/(T1 s + 1), written out (no library)."""
    return np.degrees(-np.arctan(w * T1) - w * D)


# ---------------------------------------------------------------- Nyquist


def test_nyquist_true_plant_line_is_the_plant_frequency_response(demo):
    a = demo[0].analysis
    fig = F.plot_nyquist(a)
    ln = _gid(fig, F.TRUE_LABEL, fig.axes[0])
    w = F.nyquist_frequencies(a)
    # the circuit is eight RC lags: G(jw) = prod 1/(j w RC + 1), written out independently
    g = np.prod([1.0 / (1j * w * tc + 1.0) for tc in a.true_plant.time_constants], axis=0)
    np.testing.assert_allclose(ln.get_xdata(), g.real, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ln.get_ydata(), g.imag, rtol=0, atol=1e-12)


def test_nyquist_marks_minus_one_over_the_hysteresis_df_on_its_locus(demo):
    control = pytest.importorskip("control")
    a = demo[0].analysis
    lc = a.limit_cycle
    n = control.relay_hysteresis_nonlinearity(lc.relay_amplitude, lc.hysteresis).describing_function(
        lc.amplitude)
    p = -1.0 / complex(n)
    fig = F.plot_nyquist(a)
    pt = _gid(fig, "measured", fig.axes[0])
    assert pt.get_xdata()[0] == pytest.approx(p.real, rel=1e-9)
    assert pt.get_ydata()[0] == pytest.approx(p.imag, rel=1e-9)
    assert p.imag < 0  # hysteresis moves the point below the real axis
    # the locus of -1/N(a) for a >= eps: the horizontal half-line Im = -pi eps/(4h), Re <= 0,
    # and the measured point lies on it
    locus = _gid(fig, "locus", fig.axes[0])
    im = -math.pi * lc.hysteresis / (4.0 * lc.relay_amplitude)
    np.testing.assert_allclose(locus.get_ydata(), [im, im], rtol=1e-12)
    assert max(locus.get_xdata()) == 0.0
    assert min(locus.get_xdata()) < fig.axes[0].get_xlim()[0]  # it runs across the whole view
    assert p.imag == pytest.approx(im, rel=1e-9)


def test_ideal_relay_locus_is_the_negative_real_axis(small_analysis):
    assert small_analysis.limit_cycle.hysteresis == pytest.approx(0.0, abs=1e-4)
    fig = F.plot_nyquist(small_analysis)
    locus = _gid(fig, "locus", fig.axes[0])
    np.testing.assert_allclose(locus.get_ydata(), 0.0, atol=1e-4)
    # the exact ideal-relay cycle of an FOPDT: a = K h (1 - e^{-D/T1}); -1/N = -pi a/(4h)
    a = K * (1.0 - math.exp(-D / T1))
    assert _gid(fig, "measured").get_xdata()[0] == pytest.approx(-math.pi * a / 4.0, rel=1e-3)


def test_nyquist_zoom_holds_the_intersection_and_the_overview_shows_where(demo):
    a = demo[0].analysis
    fig = F.plot_nyquist(a)
    ax, zoom = fig.axes[:2]
    p = F.measured_point(a)
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    assert x0 < p.real < x1
    assert y0 < p.imag < y1
    # zoomed: at most 1.2 |p| across, at least 5x closer than the overview
    assert x1 - x0 <= 1.3 * abs(p)
    assert (ax.get_xlim()[1] - ax.get_xlim()[0]) > 3 * (x1 - x0)
    # the true plant and every model pass through the zoom (their crossing of the locus is there)
    for line in zoom.get_lines():
        if line.get_gid() in ("locus", "measured", "harmonics", "critical") \
                or line.get_label().startswith("_"):
            continue
        x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        assert np.any((x > x0) & (x < x1) & (y > y0) & (y < y1)), line.get_label()
    # the overview marks the zoomed region with a rectangle of the zoom's limits
    r = next(p for p in ax.patches if p.get_gid() == "zoom-box")
    np.testing.assert_allclose([r.get_x(), r.get_y(), r.get_x() + r.get_width(),
                                r.get_y() + r.get_height()], [x0, y0, x1, y1], rtol=1e-9)
    # one unit is as long on both axes of both panels (a Nyquist plot keeps its angles)
    fw, fh = fig.get_size_inches()
    for axes in (ax, zoom):
        pos = axes.get_position()
        sx = pos.width * fw / np.ptp(axes.get_xlim())
        sy = pos.height * fh / np.ptp(axes.get_ylim())
        assert sx == pytest.approx(sy, rel=1e-6)


def test_nyquist_shows_the_critical_point_and_visible_harmonics(demo):
    a = demo[0].analysis
    fig = F.plot_nyquist(a)
    ax = fig.axes[0]
    crit = _gid(fig, "critical", ax)
    assert (crit.get_xdata()[0], crit.get_ydata()[0]) == (-1.0, 0.0)
    xl = ax.get_xlim()
    assert xl[0] < -1.0 < xl[1]  # the rig's -1/N is near -0.55: (-1, 0) belongs in the view
    hs = _gid(fig, "harmonics", ax)
    assert hs.get_markersize() >= 7
    assert hs.get_markeredgewidth() >= 1.2
    assert hs.get_markeredgecolor() != hs.get_markerfacecolor()
    np.testing.assert_allclose(hs.get_xdata(), [h.G.real for h in measured_harmonics(a)])
    labels = [t.get_text() for t in ax.texts]
    assert "k=1" in labels


@pytest.fixture(scope="module")
def ipdt_analysis():
    from relaytune.plants import IPDT
    from relaytune.relay import Relay, simulate_relay_experiment
    from relaytune.reports import analyze_experiment

    plant = IPDT(gain=0.5, dead_time=1.0)
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0, hysteresis=0.02), dt=0.002,
                                    duration=40.0)
    return analyze_experiment(exp.to_recording(), model="ipdt", gain=0.5, true_plant=plant,
                              methods=("exact",), rules=("simc",))


def test_integrator_tail_cannot_squash_the_critical_region(ipdt_analysis):
    a = ipdt_analysis
    fig = F.plot_nyquist(a)
    ax = fig.axes[0]
    p = F.measured_point(a)
    true = _gid(fig, F.TRUE_LABEL, ax)
    tail = float(np.min(true.get_ydata()))
    # G = K e^{-Ds}/s: at the lowest plotted frequency w0/50 the curve is 50x further out
    assert tail < -20.0 * abs(p)
    y0, y1 = ax.get_ylim()
    assert y0 > -6.0 * max(abs(p), 1.0)
    assert tail < 3.0 * y0
    assert ax.get_xlim()[0] < p.real < ax.get_xlim()[1]
    assert y0 < p.imag < y1


# ---------------------------------------------------------------- Bode


def test_bode_true_plant_magnitude_and_phase(small_analysis):
    fig = F.plot_bode(small_analysis)
    ax_m, ax_p = fig.axes[:2]
    w = F.bode_frequencies(small_analysis)
    np.testing.assert_allclose(_gid(fig, F.TRUE_LABEL, ax_m).get_ydata(),
                               K / np.sqrt(1.0 + (T1 * w) ** 2), rtol=1e-12)
    np.testing.assert_allclose(_gid(fig, F.TRUE_LABEL, ax_p).get_ydata(), _fopdt_phase_deg(w),
                               rtol=1e-9, atol=1e-9)


def test_bode_marks_minus_180_and_w180(small_analysis):
    from scipy.optimize import brentq

    fig = F.plot_bode(small_analysis)
    ax_p = fig.axes[1]
    np.testing.assert_allclose(_gid(fig, "minus180", ax_p).get_ydata(), -180.0)
    # w180 of the FOPDT solves atan(w T1) + w D = pi (independent root find)
    w180 = brentq(lambda w: math.atan(w * T1) + w * D - math.pi, 0.1, 10.0)
    marks = [ln for ln in ax_p.get_lines() if ln.get_gid() == "w180"]
    xs = sorted(ln.get_xdata()[0] for ln in marks)
    assert any(x == pytest.approx(w180, rel=1e-6) for x in xs)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(f"Pu = {2 * math.pi / w180:.4g} s" in lb for lb in labels)
    bottom, top = ax_p.get_ylim()
    assert -540.0 <= bottom <= -200.0
    assert top >= 0.0


def test_bode_measured_harmonic_phases_sit_on_the_true_branch(small_analysis):
    # noise-free cycle: the measured G(jkw0) is exact, so its unwrapped phase must equal the
    # plant's -atan(k w0 T1) - k w0 D, also beyond -360 where a naive wrap would put it
    fig = F.plot_bode(small_analysis)
    hs = _gid(fig, "harmonics", fig.axes[1])
    w = np.asarray(hs.get_xdata())
    np.testing.assert_allclose(hs.get_ydata(), _fopdt_phase_deg(w), atol=1.0)
    assert min(hs.get_ydata()) < -360.0


# ---------------------------------------------------------------- time domain


def test_measured_data_is_drawn_over_the_noise_free_trace(demo):
    a = demo[0].analysis
    fig = F.plot_data(a)
    for ax in fig.axes[:1] + fig.axes[2:3]:
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        meas, clean = lines["y measured"], lines["y noise-free (simulation)"]
        assert meas.get_zorder() > clean.get_zorder()
        assert meas.get_color() != clean.get_color()
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), a.recording.y)


def test_limit_cycle_marks_every_switch_and_the_hysteresis_band(demo):
    a = demo[0].analysis
    lc, rec = a.limit_cycle, a.recording
    fig = F.plot_limit_cycle(a)
    ax_y = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax_y.get_lines()}
    ups, downs = lines["switch of u to high"].get_xdata(), lines["switch of u to low"].get_xdata()
    # independent: the instants where the recorded u steps up / down
    du = np.diff(rec.u)
    t_up, t_down = rec.t[1:][du > 0], rec.t[1:][du < 0]
    assert len(ups) == len(t_up)
    assert len(downs) == len(t_down)
    np.testing.assert_allclose(np.sort(ups), t_up, atol=1.01 * lc.dt)
    np.testing.assert_allclose(np.sort(downs), t_down, atol=1.01 * lc.dt)
    band = next(p for p in ax_y.patches if "switching band" in str(p.get_label()))
    ys = band.get_path().transformed(band.get_patch_transform()).vertices[:, 1]
    assert ys.max() - ys.min() == pytest.approx(2.0 * lc.hysteresis, rel=1e-9)
    # the rig's relay switches about the setpoint 0: the band is centred there
    assert abs(0.5 * (ys.max() + ys.min())) < 0.05 * lc.amplitude


def test_step_figure_true_plant_line_is_the_fopdt_step(small_analysis):
    fig = F.plot_steps(small_analysis)
    ln = _gid(fig, F.TRUE_LABEL)
    t, y = np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())
    ref = np.where(t >= D, K * (1.0 - np.exp(-(t - D) / T1)), 0.0)
    np.testing.assert_allclose(y, ref, atol=2e-3)


def test_waveform_figure_shows_the_folded_cycle(small_analysis):
    lc = small_analysis.limit_cycle
    fig = F.plot_waveforms(small_analysis)
    ln = next(x for x in fig.axes[0].get_lines() if x.get_label().startswith("measured, folded"))
    np.testing.assert_allclose(ln.get_xdata(), lc.waveform.phase * lc.period)
    np.testing.assert_allclose(ln.get_ydata(), lc.waveform.y)  # operating point y0 = 0
    true = next(x for x in fig.axes[0].get_lines() if x.get_label().startswith(F.TRUE_LABEL))
    # the true plant's predicted cycle peaks at the exact amplitude K h (1 - e^{-D/T1})
    # (sampled on 512 points per period: the kinked peak is missed by at most a slope x step)
    assert np.max(true.get_ydata()) == pytest.approx(K * (1.0 - math.exp(-D / T1)), abs=3e-3)


# ---------------------------------------------------------------- closed loop


def test_closed_loop_has_every_rule_model_and_true_plant_and_the_actuator_range(small_analysis):
    a = small_analysis
    for kind, fn in (("setpoint", F.plot_closed_loop), ("load", F.plot_closed_loop_load)):
        fig = fn(a)
        gids = {ln.get_gid() for ax in fig.axes for ln in ax.get_lines()}
        for rule in F.closed_loop_candidates(a):
            assert f"{rule}:true:y" in gids, (kind, rule)
            assert f"{rule}:model:y" in gids, (kind, rule)
            true = getattr(a.true[rule].metrics, kind)
            np.testing.assert_array_equal(_gid(fig, f"{rule}:true:y").get_ydata(), true.y)
            model = getattr(a.tunings[rule].metrics, kind)
            np.testing.assert_array_equal(_gid(fig, f"{rule}:model:u").get_ydata(), model.u)
            # relay of height 1 about u0 = 0: the range the test drove u over is -1 .. 1
            limits = sorted(ln.get_ydata()[0] for ax in fig.axes for ln in ax.get_lines()
                            if ln.get_gid() == f"{rule}:limit")
            assert limits == pytest.approx([-1.0, 1.0], abs=1e-9)
    cands = F.closed_loop_candidates(a)
    assert set(cands) == {"auto", "simc", "zn", "zn-relay"}
    # integral action: the setpoint response settles at the unit setpoint
    assert cands["simc"].setpoint.y[-1] == pytest.approx(1.0, abs=1e-3)


def test_actuator_range_prefers_the_controllers_limits(small_analysis):
    from dataclasses import replace

    tu = small_analysis.tunings["simc"]

    class WithLimits:
        pid = replace(tu.pid, output_limits=(-0.3, 0.7))

    lo, hi, what = F.actuator_range(small_analysis, WithLimits())
    assert (lo, hi) == (-0.3, 0.7)
    assert "controller output limits" in what


# ---------------------------------------------------------------- every figure


@pytest.fixture(scope="module")
def demo_figures(demo):
    """Every report figure of the demo, drawn once (module-scoped: they cost seconds)."""
    import matplotlib.pyplot as plt

    plt.close("all")
    figs = {name: fn(demo[0].analysis) for name, fn in F.FIGURES.items()}
    open_after = plt.get_fignums()
    for fig in figs.values():
        fig.canvas.draw()
    return figs, open_after


def test_every_figure_is_1200_px_wide_at_150_dpi_and_not_in_pyplot(demo_figures):
    from matplotlib.figure import Figure

    figs, open_after = demo_figures
    assert open_after == []  # building the figures registered none with pyplot
    for name, fig in figs.items():
        assert isinstance(fig, Figure)
        w, h = fig.get_size_inches() * fig.dpi
        assert (round(w), fig.dpi) == (1200, 150), name
        assert 600 <= h <= 1800, name


def test_every_axis_label_has_a_unit_and_the_recorded_units_are_used(demo_figures):
    units = re.compile(r"\[[^\]]+\]$")
    seen = set()
    for name, fig in demo_figures[0].items():
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if label:
                    assert units.search(label), (name, label)
                    seen.add(label)
    # the demo records volts (its sidecar "units"): no a.u. anywhere
    assert not [s for s in seen if "a.u." in s]
    assert "output y [V]" in seen
    assert "Re G(jω) [V/V]" in seen


def test_legends_sit_outside_every_axes(demo_figures):
    for name, fig in demo_figures[0].items():
        assert all(ax.get_legend() is None for ax in fig.axes), name
        renderer = fig.canvas.get_renderer()
        for legend in fig.legends:
            box = legend.get_window_extent(renderer)
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent(renderer)), name


def test_analysis_plot_returns_each_figure(small_analysis):
    from matplotlib.figure import Figure

    for kind in F.FIGURES:
        assert isinstance(small_analysis.plot(kind), Figure)


def test_actuator_range_far_beyond_the_responses_is_named_not_drawn():
    from relaytune._style import new_figure
    from relaytune.reports._fig_closed_loop import _draw_limits

    ax = new_figure("small").subplots()
    # |u| reaches 3: a range of +-10 is drawn, a range of +-50 would flatten it and is named
    assert _draw_limits([(ax, "simc", (-10.0, 10.0, "range"))], 3.0) is None
    assert sorted(ln.get_ydata()[0] for ln in ax.get_lines()) == [-10.0, 10.0]
    ax2 = new_figure("small").subplots()
    off = _draw_limits([(ax2, "simc", (-50.0, 50.0, "range"))], 3.0)
    assert ax2.get_lines() == []
    assert off == "range (u − u0 = -50 to 50): beyond the axes, never reached"


def test_a_record_without_u_still_marks_each_switch_by_its_direction(small_experiment):
    from relaytune.reports import analyze_experiment
    from relaytune.signals import Recording

    rec = small_experiment.to_recording()
    a = analyze_experiment(Recording(t=rec.t, y=rec.y), relay_height=1.0, gain=1.0,
                           methods=("exact",), rules=("simc",))
    fig = F.plot_limit_cycle(a)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    ups, downs = lines["switch of u to high"].get_xdata(), lines["switch of u to low"].get_xdata()
    # the recorded u (not given to the analysis) says when and which way the relay switched;
    # from y alone the first switch, in the start-up transient, may go unseen
    du = np.diff(rec.u)
    for marks, true in ((ups, rec.t[1:][du > 0]), (downs, rec.t[1:][du < 0])):
        assert len(true) - 1 <= len(marks) <= len(true)
        assert np.max(np.min(np.abs(np.subtract.outer(marks, true)), axis=1)) < 2 * a.limit_cycle.dt
    assert "u not recorded" in [t.get_text() for t in fig.axes[1].texts]
