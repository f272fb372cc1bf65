"""Plots of relay experiments (matplotlib imported lazily, never through pyplot)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from relaytune._style import (
    MEASURED_COLOR,
    OVER_CLEAN_COLOR,
    SETPOINT_STYLE,
    TRUE_STYLE,
    axis_label,
    figure_of,
    legend_below,
    new_figure,
    units_of,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_experiment(exp: Any, *, ax: Any = None, units: Mapping[str, str] | None = None) -> Figure:
    """``y`` (measured, over the noise-free ``y_true``) and the setpoint above ``u``; the Figure.

    `ax` is one Axes (``u`` then goes on a twin axis) or two (``y``, ``u``).
    """
    if ax is None:
        fig = new_figure("wide")
        ax_y, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(1.6, 1.0))
    else:
        axes = list(ax) if isinstance(ax, (list, tuple)) else [ax]
        ax_y = axes[0]
        fig = figure_of(ax_y)
        ax_u = axes[1] if len(axes) > 1 else ax_y.twinx()
    yu, uu = units_of(units, "y"), units_of(units, "u")
    noisy = getattr(exp, "y_true", None) is not None and exp.settings.noise_std > 0
    if noisy:
        ax_y.plot(exp.t, exp.y_true, label="y noise-free", **{**TRUE_STYLE, "lw": 1.6})
    ax_y.plot(exp.t, exp.y, lw=0.7, color=OVER_CLEAN_COLOR if noisy else MEASURED_COLOR,
              label="y measured", zorder=3)
    ax_y.plot(exp.t, exp.r, label="setpoint r", **SETPOINT_STYLE)
    ax_y.set_ylabel(axis_label("output y", yu))
    ax_u.plot(exp.t, exp.u, drawstyle="steps-post", color=MEASURED_COLOR, lw=0.9, label="u")
    ax_u.set_ylabel(axis_label("input u", uu))
    ax_u.set_xlabel(axis_label("time t", "s"))
    ax_y.set_title(f"relay experiment on {exp.plant.label()}", fontsize="medium")
    if ax is None:
        legend_below(fig)
    return fig
