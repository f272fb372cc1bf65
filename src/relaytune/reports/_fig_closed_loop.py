"""The report's closed-loop figures: set-point and load steps for every rule, small multiples.

One panel per tuning rule (the recommended one first), output above controller output.
Where the true plant is known its response is the solid black line and the identified
model's prediction the dashed one, so a reader sees at once where the model misleads;
the actuator range (:func:`actuator_range`) is drawn on every controller-output panel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from relaytune._style import (
    ALERT_COLOR,
    GRID_STYLE,
    LIMIT_STYLE,
    SETPOINT_STYLE,
    TRUE_STYLE,
    axis_label,
    legend_below,
    legend_height,
    new_figure,
    style_for,
)
from relaytune.reports._figure_common import TRUE_LABEL, figure_units
from relaytune.reports.analysis import Analysis, TrueEvaluation
from relaytune.tuning import Tuning

__all__ = ["actuator_range", "closed_loop_candidates", "plot_closed_loop", "plot_closed_loop_load"]

#: panels per row of the small multiples
COLUMNS = 4


def _operating_input(analysis: Analysis) -> float:
    meta = dict(analysis.recording.metadata)
    given = meta.get("settings")
    settings: dict[str, Any] = given if isinstance(given, dict) else {}
    op = settings.get("operating_point", meta.get("operating_point"))
    if op is not None:
        try:
            return float(op[0])
        except (TypeError, ValueError, IndexError):  # not a (u0, y0) pair: fall back on the cycle
            pass
    u_mean = analysis.limit_cycle.u_mean
    return float(u_mean) if math.isfinite(u_mean) else 0.0


def actuator_range(analysis: Analysis, tuning: Tuning | None = None
                   ) -> tuple[float, float, str] | None:
    """(low, high, what) of the plant input as a deviation from the operating point, or None.

    First found: the controller's own output limits; the actuator limits stored with the
    record (``relay.output_limits``); the two levels the relay drove ``u`` to during the
    test (the range known to be available). The operating input is the record's operating
    point, else the mean of ``u`` over the cycle (what holds ``y`` at the setpoint).
    """
    pid_limits = getattr(tuning.pid, "output_limits", None) if tuning is not None else None
    if pid_limits is not None:
        lo, hi = (float(v) for v in pid_limits)
        return lo, hi, f"controller output limits {lo:.4g} to {hi:.4g}"
    u0 = _operating_input(analysis)
    relay = dict(analysis.recording.metadata).get("relay")
    limits = relay.get("output_limits") if isinstance(relay, dict) else None
    if limits is not None and len(limits) == 2:
        lo, hi = float(limits[0]), float(limits[1])
        return lo - u0, hi - u0, f"actuator limits of the record, u = {lo:.4g} to {hi:.4g}"
    lc = analysis.limit_cycle
    if math.isfinite(lc.u_low) and math.isfinite(lc.u_high):
        return (lc.u_low - u0, lc.u_high - u0,
                f"u range of the relay test, u = {lc.u_low:.4g} to {lc.u_high:.4g}")
    return None


def closed_loop_candidates(analysis: Analysis, rules: Sequence[str] | None = None
                           ) -> dict[str, Any]:
    """rule -> ClosedLoopMetrics of the closed-loop figures (on the true plant when known).

    Default: every rule that produced a stable controller, in analysis order; 'auto' is
    left out when it is the same controller as the rule it chose.
    """
    names = tuple(rules) if rules is not None else tuple(_rules(analysis))
    out: dict[str, Any] = {}
    for rule in names:
        tu = analysis.tunings.get(rule)
        if not isinstance(tu, Tuning):
            continue
        if analysis.true_plant is not None:
            ev = analysis.true.get(rule)
            metrics = ev.metrics if isinstance(ev, TrueEvaluation) else None
        else:
            metrics = tu.metrics
        if metrics is not None and metrics.stable and metrics.setpoint is not None:
            out[rule] = metrics
    return out


def _same(a: Tuning, b: Tuning) -> bool:
    return all(math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12)
               for x, y in ((a.kp, b.kp), (a.ki, b.ki), (a.kd, b.kd), (a.tf, b.tf)))


def _rules(analysis: Analysis) -> list[str]:
    """Rules with a controller, the recommended first; a duplicate of the recommended dropped."""
    tunings = analysis.successful_tunings()
    first = analysis.recommended_rule if analysis.recommended_rule in tunings else None
    order = ([first] if first else []) + [r for r in tunings if r != first]
    best = tunings.get(first) if first else None
    return [r for r in order if r == first or best is None
            or not (r == best.rule and _same(tunings[r], best))]


def _title(analysis: Analysis, rule: str) -> str:
    tu = analysis.tunings[rule]
    assert isinstance(tu, Tuning)
    name = f"{rule} = {tu.rule}" if tu.rule != rule else rule
    return f"★ {name}" if rule == analysis.recommended_rule else name


def _responses(analysis: Analysis, rule: str, kind: str) -> tuple[Any, Any]:
    tu = analysis.tunings[rule]
    model = getattr(tu.metrics, kind) if isinstance(tu, Tuning) and tu.metrics is not None else None
    ev = analysis.true.get(rule)
    true = getattr(ev.metrics, kind) if isinstance(ev, TrueEvaluation) and ev.metrics.stable else None
    return model, true


def _t_end(analysis: Analysis, rules: list[str], kind: str) -> float:
    ends, longest = [], 0.0
    for rule in rules:
        for m in (getattr(analysis.tunings[rule], "metrics", None),
                  getattr(analysis.true.get(rule), "metrics", None)):
            if m is None or not m.stable:
                continue
            resp = getattr(m, kind)
            longest = max(longest, float(resp.t[-1]))
            e = m.settling_time if kind == "setpoint" else m.settling_time_load
            if math.isfinite(e) and e > 0:
                ends.append(e)
    if not ends:
        return longest or 1.0
    return min(longest, max(1.3 * float(np.percentile(ends, 75)), 1.2 * ends[0]))


#: actuator limits further out than this many times the largest |u| shown are not drawn to scale
_LIMIT_SCALE = 4.0


def _draw_limits(limits: list[tuple[Any, str, tuple[float, float, str] | None]],
                 u_peak: float) -> str | None:
    """Draw each panel's actuator range; return its description when it lies off scale.

    A range more than :data:`_LIMIT_SCALE` times wider than the largest controller output
    shown would flatten every response: it is then named in the legend (u stays inside it)
    instead of drawn.
    """
    off = None
    for ax_u, rule, rng in limits:
        if rng is None:
            continue
        lo, hi, what = rng
        label = f"{what} (u − u0 = {lo:.4g} to {hi:.4g})"
        if max(abs(lo), abs(hi)) <= _LIMIT_SCALE * max(u_peak, 1e-300):
            for v in (lo, hi):
                ax_u.axhline(v, label=label, gid=f"{rule}:limit", **LIMIT_STYLE)
        else:
            off = f"{label}: beyond the axes, never reached"
    return off


def _legend_entries(fig: Any, off_scale: str | None) -> tuple[list[Any], list[str]]:
    from matplotlib.lines import Line2D

    seen: dict[str, Any] = {}
    for ax in fig.axes:
        for h, lb in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lb, h)
    if off_scale is not None:
        seen[off_scale] = Line2D([], [], **LIMIT_STYLE)
    return list(seen.values()), list(seen)


def _plot(analysis: Analysis, kind: str) -> Any:
    units = figure_units(analysis)
    rules = [r for r in _rules(analysis) if any(x is not None for x in _responses(analysis, r, kind))]
    n = max(len(rules), 1)
    cols = min(COLUMNS, n)
    rows = math.ceil(n / cols)
    width, height = 8.0, 1.0 + 2.25 * rows
    fig = new_figure((width, height))
    outer = fig.add_gridspec(rows, cols, wspace=0.1, hspace=0.3)
    t_end = _t_end(analysis, rules, kind)
    first_y = first_u = None
    method = analysis.recommended_method
    resolved = analysis.identification.method
    if resolved != method:
        method = f"{method} = {resolved}"
    model_style = {**style_for(resolved), "lw": 1.4}
    u_peak = 0.0
    limits: list[tuple[Any, str, tuple[float, float, str] | None]] = []
    for i, rule in enumerate(rules):
        cell = outer[i // cols, i % cols].subgridspec(2, 1, height_ratios=(1.55, 1.0), hspace=0.08)
        ax_y = fig.add_subplot(cell[0], sharex=first_y, sharey=first_y)
        ax_u = fig.add_subplot(cell[1], sharex=first_y, sharey=first_u)
        first_y, first_u = first_y or ax_y, first_u or ax_u
        model, true = _responses(analysis, rule, kind)
        if true is not None:
            ax_y.plot(true.t, true.y, label=TRUE_LABEL, gid=f"{rule}:true:y", **{**TRUE_STYLE, "lw": 1.5})
            ax_u.plot(true.t, true.u, gid=f"{rule}:true:u", **{**TRUE_STYLE, "lw": 1.2})
        elif analysis.true_plant is not None:
            ax_y.text(0.5, 0.5, "unstable on the true plant", ha="center", va="center",
                      transform=ax_y.transAxes, fontsize="small", color=ALERT_COLOR, zorder=8,
                      bbox={"facecolor": "white", "edgecolor": ALERT_COLOR, "lw": 0.6, "pad": 2})
        if model is not None:
            ax_y.plot(model.t, model.y, label=f"predicted on the model ({method})",
                      gid=f"{rule}:model:y", **model_style)
            ax_u.plot(model.t, model.u, gid=f"{rule}:model:u", **model_style)
        ref = true if true is not None else model
        ax_y.plot(ref.t, ref.r, label="setpoint r", **SETPOINT_STYLE)
        for resp in (model, true):
            if resp is not None:
                shown = resp.t <= t_end
                u_peak = max(u_peak, float(np.max(np.abs(resp.u[shown]), initial=0.0)))
        tuned = analysis.tunings[rule]
        assert isinstance(tuned, Tuning)  # _rules lists the rules that produced a controller
        limits.append((ax_u, rule, actuator_range(analysis, tuned)))
        ax_y.set_title(_title(analysis, rule), fontsize="small", pad=3)
        for a in (ax_y, ax_u):
            a.tick_params(labelsize=7)
            a.grid(True, **GRID_STYLE)
        ax_y.tick_params(labelbottom=False)
        if i % cols:
            ax_y.tick_params(labelleft=False)
            ax_u.tick_params(labelleft=False)
        else:
            ax_y.set_ylabel(axis_label("y − y0", units["y"]), fontsize="small")
            ax_u.set_ylabel(axis_label("u − u0", units["u"]), fontsize="small")
        if i // cols == rows - 1 or i + cols >= len(rules):
            ax_u.set_xlabel(axis_label("time", "s"), fontsize="small")
        else:
            ax_u.tick_params(labelbottom=False)
    if first_y is not None:
        first_y.set_xlim(0.0, t_end)
        # small multiples read by shape: a few ticks each (ticks are most of the drawing cost)
        from matplotlib.ticker import MaxNLocator

        first_y.xaxis.set_major_locator(MaxNLocator(nbins=4))
        first_y.yaxis.set_major_locator(MaxNLocator(nbins=3))
        first_u.yaxis.set_major_locator(MaxNLocator(nbins=2))  # type: ignore[union-attr]
    off_scale = _draw_limits(limits, u_peak)
    where = "true plant solid, model dashed" if analysis.true_plant is not None \
        else f"on the model ({method})"
    if kind == "setpoint":
        step = f"{1:g} {units['y']}" if units["y"] else "1"
        title = f"Set-point step of {step} at t = 0, every rule (★ recommended): {where}"
    else:
        step = f"{1:g} {units['u']}" if units["u"] else "1"
        title = f"Load step of {step} at the plant input, every rule (★ recommended): {where}"
    fig.suptitle(title, fontsize="medium", y=1.0 - 0.12 / height)
    # a fixed grid: place it by hand (tight layout costs seconds on 2 x 14 axes)
    handles, labels = _legend_entries(fig, off_scale)
    legend = legend_below(fig, handles=handles, labels=labels, tight=False)
    outer.update(left=0.68 / width, right=1.0 - 0.12 / width, top=1.0 - 0.5 / height,
                 bottom=legend_height(fig, legend) + 0.5 / height)
    for ax in fig.axes:  # the nested cells do not follow the outer grid by themselves
        ax.set_position(ax.get_subplotspec().get_position(fig))
    return fig


def plot_closed_loop(analysis: Analysis) -> Any:
    """Set-point step responses (output and controller output) of every tuning rule."""
    return _plot(analysis, "setpoint")


def plot_closed_loop_load(analysis: Analysis) -> Any:
    """Load-disturbance step responses (a step at the plant input) of every tuning rule."""
    return _plot(analysis, "load")
