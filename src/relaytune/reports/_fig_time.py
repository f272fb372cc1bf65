"""The report's time-domain figures: the record, the limit cycle, model waveforms, steps."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from relaytune._style import (
    MEASURED_COLOR,
    OVER_CLEAN_COLOR,
    PALETTE,
    SETPOINT_STYLE,
    TRUE_STYLE,
    ZERO_STYLE,
    axis_label,
    legend_below,
    new_figure,
    record_axes,
    style_for,
)
from relaytune.exceptions import RelayTuneError
from relaytune.identification import predict_limit_cycle
from relaytune.plants import Plant, step_response
from relaytune.relay import Relay
from relaytune.reports._figure_common import TRUE_LABEL, figure_units, model_label, models
from relaytune.reports.analysis import Analysis, operating_output

__all__ = ["plot_data", "plot_limit_cycle", "plot_steps", "plot_waveforms"]


def _detail_window(analysis: Analysis) -> tuple[float, float]:
    """The last two periods of the record (the detail panel of :func:`plot_data`)."""
    rec, lc = analysis.recording, analysis.limit_cycle
    end = float(rec.t[-1])
    return max(float(rec.t[0]), end - 2.0 * lc.period), end


def _draw_record(ax_y: Any, ax_u: Any, analysis: Analysis, sl: slice) -> None:
    rec = analysis.recording
    t = rec.t[sl]
    if rec.y_true is not None:
        # the clean trace underneath, the measured samples over it: the noise stays visible
        ax_y.plot(t, rec.y_true[sl], label="y noise-free (simulation)", **{**TRUE_STYLE, "lw": 1.8})
        ax_y.plot(t, rec.y[sl], lw=0.6, color=OVER_CLEAN_COLOR, alpha=0.75, label="y measured", zorder=3)
    else:
        ax_y.plot(t, rec.y[sl], lw=0.7, color=MEASURED_COLOR, label="y measured", zorder=3)
    if rec.r is not None:
        ax_y.plot(t, rec.r[sl], label="setpoint r", **SETPOINT_STYLE)
    if rec.u is not None:
        ax_u.plot(t, rec.u[sl], lw=0.9, color=MEASURED_COLOR, drawstyle="steps-post",
                  label="u recorded")
    else:
        ax_u.text(0.5, 0.5, "u not recorded", ha="center", va="center", transform=ax_u.transAxes)


def plot_data(analysis: Analysis) -> Any:
    """The recorded output ``y`` (drawn over the noise-free ``y_true`` when known) and ``u``,
    the whole record and, beside it, its last two periods in detail."""
    rec = analysis.recording
    units = figure_units(analysis)
    fig = new_figure("wide")
    ax_y, ax_u, ax_dy, ax_du = record_axes(fig, width_ratios=(2.5, 1.0))
    _draw_record(ax_y, ax_u, analysis, slice(None))
    t0, t1 = _detail_window(analysis)
    i0, i1 = np.searchsorted(rec.t, [t0, t1])
    _draw_record(ax_dy, ax_du, analysis, slice(max(int(i0) - 1, 0), int(i1) + 1))
    ax_dy.set_xlim(t0, t1)
    ax_y.set_title("whole record", fontsize="medium")
    ax_dy.set_title("last two periods", fontsize="medium")
    ax_y.set_ylabel(axis_label("output y", units["y"]))
    ax_u.set_ylabel(axis_label("input u", units["u"]))
    for a in (ax_u, ax_du):
        a.set_xlabel(axis_label("time t", "s"))
    for a in (ax_y, ax_dy):
        a.tick_params(labelbottom=False)
    for a in (ax_dy, ax_du):
        a.tick_params(labelleft=False)
    dt = float(np.median(np.diff(rec.t)))
    fig.suptitle(f"Recorded experiment: {rec.t.size} samples, dt = {dt:.3g} s, "
                 f"{float(rec.t[-1] - rec.t[0]):.4g} s", fontsize="large")
    legend_below(fig, [ax_y, ax_u], top=0.95)
    return fig


def plot_limit_cycle(analysis: Analysis) -> Any:
    """The measured limit cycle: used cycles shaded, switches marked, switching band, folded."""
    return analysis.limit_cycle.plot(units=figure_units(analysis))


def _predicted(plant: Plant, relay: dict[str, float], lc: Any) -> Any:
    r = Relay(amplitude=relay.get("amplitude", lc.relay_amplitude),
              hysteresis=max(relay.get("hysteresis", 0.0), 0.0), bias=relay.get("bias", 0.0))
    return predict_limit_cycle(plant, r, period_guess=lc.period)


def plot_waveforms(analysis: Analysis) -> Any:
    """The folded (synchronously averaged) measured cycle with each model's exact limit cycle.

    Time runs from the switch of ``u`` to high; the measured output is shown as a
    deviation from the operating point, like the models' predictions
    (:func:`relaytune.identification.predict_limit_cycle`).
    """
    lc = analysis.limit_cycle
    units = figure_units(analysis)
    y0 = operating_output(analysis)
    fig = new_figure("wide")
    ax = fig.subplots()
    wf = lc.waveform
    t_meas = wf.phase * lc.period
    ax.fill_between(t_meas, wf.y - y0 - wf.y_std, wf.y - y0 + wf.y_std, color=PALETTE["fill"],
                    lw=0, label="measured ± 1 std", zorder=1)
    ax.plot(t_meas, wf.y - y0, color=MEASURED_COLOR, lw=3.0, alpha=0.55,
            label=f"measured, folded (P = {lc.period:.4g} s, a = {lc.amplitude:.4g})", zorder=2)
    curves: dict[str, Any] = dict(models(analysis))
    if analysis.true_plant is not None:
        curves[TRUE_LABEL] = analysis.true_plant
    for i, (label, obj) in enumerate(curves.items()):
        plant = obj if isinstance(obj, Plant) else obj.model
        relay = analysis.identification.relay if isinstance(obj, Plant) else obj.relay
        try:
            pc = _predicted(plant, relay, lc)
        except RelayTuneError:
            continue
        # predicted time 0 is the switch to low; shift to the switch to high
        t = np.mod(pc.t - pc.half_period_low, pc.period)
        order = np.argsort(t)
        style = ({**TRUE_STYLE, "lw": 1.6} if label == TRUE_LABEL else style_for(label, i))
        ax.plot(t[order], pc.y[order], label=f"{label} (P = {pc.period:.4g} s, a = {pc.amplitude:.4g})",
                **style)
    ax.axvline(lc.half_period_high, color=PALETTE["silver"], lw=0.7, ls=":", zorder=0)
    ax.set_xlabel(axis_label("time since u switched high", "s"))
    ax.set_ylabel(axis_label("y − y0", units["y"]))
    ax.set_title("One period: the measured cycle and each model's exact limit cycle", fontsize="medium")
    legend_below(fig)
    return fig


def _step_horizon(curves: dict[str, Plant]) -> float:
    horizon = 0.0
    for plant in curves.values():
        slow = max([*plant._time_constants(), 1e-3])
        horizon = max(horizon, plant.dead_time + 8.0 * slow if plant.stable
                      else 10.0 * max(plant.dead_time, slow))
    return horizon if math.isfinite(horizon) and horizon > 0 else 1.0


def plot_steps(analysis: Analysis) -> Any:
    """Responses to a unit step of ``u`` of the true plant (if known) and every identified model."""
    units = figure_units(analysis)
    found = models(analysis)
    curves: dict[str, Plant] = {f"{k}: {model_label(r)}": r.model for k, r in found.items()}
    if analysis.true_plant is not None:
        curves[f"{TRUE_LABEL}: {analysis.true_plant.spec}"] = analysis.true_plant
    horizon = _step_horizon(curves)
    fig = new_figure("wide")
    ax = fig.subplots()
    for i, (label, plant) in enumerate(curves.items()):
        t, y = step_response(plant, horizon, n=1500)
        style = ({**TRUE_STYLE, "lw": 2.0} if label.startswith(TRUE_LABEL) else style_for(label, i))
        ax.plot(t, y, label=label, gid=label.split(":")[0], **style)
    ax.axhline(0.0, **ZERO_STYLE)
    ax.set_xlim(0.0, horizon)
    ax.set_xlabel(axis_label("time since the step", "s"))
    ax.set_ylabel(axis_label("y − y0", units["y"]))
    step = f"1 {units['u']}" if units["u"] else "1"
    ax.set_title(f"Response to a step of {step} in u at t = 0", fontsize="medium")
    legend_below(fig)
    return fig
