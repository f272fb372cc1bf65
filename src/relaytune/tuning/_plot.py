"""Plots of tuning results (matplotlib imported lazily, never through pyplot)."""

from __future__ import annotations

from typing import Any

import numpy as np

from relaytune._style import (
    CRITICAL_STYLE,
    DIMENSIONLESS,
    LIMIT_STYLE,
    PALETTE,
    SETPOINT_STYLE,
    ZERO_STYLE,
    axis_label,
    figure_of,
    figure_with_axes,
    legend_below,
    new_figure,
)

_Y = {"color": PALETTE["navy"], "lw": 1.5}
_U = {"color": PALETTE["orange"], "lw": 1.2}


def _limits(ax: Any, limits: Any) -> None:
    if limits is None:
        return
    lo, hi = limits
    for i, v in enumerate((lo, hi)):
        if v is not None and np.isfinite(v):
            ax.axhline(v, label="output limits" if i == 0 or lo is None else None, **LIMIT_STYLE)


def plot_response(resp: Any, *, ax: Any = None, output_limits: Any = None) -> Any:
    """One closed-loop response: output and setpoint above the controller output; the Figure."""
    if ax is None:
        fig = new_figure("wide")
        ax_y, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(1.5, 1.0))
    else:
        ax_y, fig = ax, figure_of(ax)
        ax_u = ax_y.twinx()
    ax_y.plot(resp.t, resp.y, label="output y", **_Y)
    ax_y.plot(resp.t, resp.r, label="setpoint r", **SETPOINT_STYLE)
    ax_y.set_ylabel(axis_label("output y", None))
    ax_u.plot(resp.t, resp.u, label="controller output u", **_U)
    _limits(ax_u, output_limits)
    ax_u.set_ylabel(axis_label("input u", None))
    ax_u.set_xlabel(axis_label("time since the step", "s"))
    ax_y.set_title(f"{resp.kind} step of {resp.size:g} at t = 0", fontsize="medium")
    if ax is None:
        legend_below(fig)
    return fig


def plot_metrics(metrics: Any, *, ax: Any = None) -> Any:
    """Setpoint and load responses of one :class:`ClosedLoopMetrics`, side by side; the Figure."""
    if ax is None:
        fig = new_figure("wide")
        axes = fig.subplots(2, 2, sharex="col", height_ratios=(1.5, 1.0))
        ys, us = axes[0], axes[1]
    else:
        ys = list(np.atleast_1d(ax))
        us = [None] * len(ys)
        fig = figure_of(ys[0])
    if not metrics.stable:
        ys[0].text(0.5, 0.5, "closed loop unstable", ha="center", transform=ys[0].transAxes)
        return fig
    for a, b, resp in zip(ys, us, (metrics.setpoint, metrics.load), strict=False):
        a.plot(resp.t, resp.y, label="output y", **_Y)
        a.plot(resp.t, resp.r, label="setpoint r", **SETPOINT_STYLE)
        a.set_title(f"{resp.kind} step of {resp.size:g} at t = 0", fontsize="medium")
        if b is not None:
            b.plot(resp.t, resp.u, label="controller output u", **_U)
            b.set_xlabel(axis_label("time since the step", "s"))
        else:
            a.set_xlabel(axis_label("time since the step", "s"))
    ys[0].set_ylabel(axis_label("output y", None))
    if us[0] is not None:
        us[0].set_ylabel(axis_label("input u", None))
    ys[0].text(0.98, 0.05, f"overshoot {100 * metrics.overshoot:.1f} %\nIAE {metrics.iae_setpoint:.3g}",
               ha="right", va="bottom", transform=ys[0].transAxes, fontsize="small")
    if len(ys) > 1:
        ys[1].text(0.98, 0.95, f"IAE {metrics.iae_load:.3g}", ha="right", va="top",
                   transform=ys[1].transAxes, fontsize="small")
    if ax is None:
        legend_below(fig)
    return fig


def plot_nyquist(margins: Any, plant: Any, pid: Any, *, ax: Any = None) -> Any:
    """Nyquist curve of ``L = C G`` with the circle ``|1 + L| = 1/Ms`` around -1; the Figure."""
    from relaytune.tuning.robustness import frequency_grid

    fig, ax, made = figure_with_axes(ax, (6.0, 5.4))
    w = frequency_grid(plant)
    loop = pid.frequency_response(w) * plant.frequency_response(w)
    keep = np.abs(loop) < 5.0
    ax.plot(loop.real[keep], loop.imag[keep], color=PALETTE["navy"], lw=1.5,
            label="L(jω) = C(jω) G(jω)")
    th = np.linspace(0, 2 * np.pi, 200)
    r = 1.0 / margins.ms
    ax.plot(-1 + r * np.cos(th), r * np.sin(th), color=PALETTE["red"], ls=(0, (5, 2)), lw=1.1,
            label=f"|1 + L| = 1/Ms, Ms = {margins.ms:.2f}")
    ax.plot([-1], [0], label="(−1, 0)", **CRITICAL_STYLE)
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-3, 1.5)
    ax.set_aspect("equal")
    ax.axhline(0.0, **ZERO_STYLE)
    ax.axvline(0.0, **ZERO_STYLE)
    ax.set_xlabel(axis_label("Re L(jω)", DIMENSIONLESS))
    ax.set_ylabel(axis_label("Im L(jω)", DIMENSIONLESS))
    ax.set_title(f"gain margin {margins.gm:.2f}, phase margin {margins.pm:.0f}°", fontsize="medium")
    if made:
        legend_below(fig)
    return fig
