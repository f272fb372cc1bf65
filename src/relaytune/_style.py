"""The one home of how relaytune draws: palette, line styles, sizes, figures, labels, legends.

Every figure of the package (the report's and each result's ``.plot()``) is a
:class:`matplotlib.figure.Figure` made by :func:`new_figure`: never registered with
pyplot, so nothing leaks into a notebook's or a script's global figure list and a
notebook shows each figure once. Sizes are for a 1280 px page at :data:`DPI`
(8 in = 1200 px wide).

Series are told apart by colour *and* dash, so a figure printed in greyscale still
separates them: the method colours have CIE lightnesses ``L*`` 22, 31, ..., 76
(9 apart, :func:`lightness`), the true plant is black and solid, and
measured points are markers, never lines.

Examples
--------
>>> from relaytune._style import DPI, axis_label, new_figure, style_for
>>> fig = new_figure("wide")
>>> [round(v * DPI) for v in fig.get_size_inches()]
[1200, 690]
>>> axis_label("time", "s"), axis_label("output y", None)
('time [s]', 'output y [a.u.]')
>>> style_for("exact")["color"]
'#ac3326'
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "ALERT_COLOR",
    "CRITICAL_STYLE",
    "DIMENSIONLESS",
    "DPI",
    "GRID_STYLE",
    "HARMONIC_STYLE",
    "LIMIT_STYLE",
    "MEASURED_COLOR",
    "METHOD_STYLES",
    "OVER_CLEAN_COLOR",
    "PALETTE",
    "POINT_STYLE",
    "SETPOINT_STYLE",
    "SIZES",
    "SWITCH_DOWN",
    "SWITCH_UP",
    "TRUE_STYLE",
    "UNKNOWN_UNIT",
    "ZERO_STYLE",
    "axis_label",
    "figure_of",
    "figure_with_axes",
    "finite_range",
    "legend_below",
    "legend_height",
    "lightness",
    "new_figure",
    "ratio_unit",
    "record_axes",
    "style_for",
    "units_of",
]

#: resolution of every saved figure (dots per inch)
DPI = 150
#: figure sizes in inches; at DPI, 8 in = 1200 px fits a 1280 px page beside its margins
SIZES: dict[str, tuple[float, float]] = {
    "wide": (8.0, 4.6),
    "tall": (8.0, 6.4),
    "nyquist": (8.0, 5.6),
    "grid": (8.0, 9.6),
    "small": (6.0, 4.0),
}
#: unit shown when a signal's unit is not recorded ("arbitrary units")
UNKNOWN_UNIT = "a.u."
#: unit of a dimensionless quantity (a loop gain)
DIMENSIONLESS = "–"

#: every colour the figures use, by name (the method colours have L* 22, 31, ..., 76)
PALETTE: dict[str, str] = {
    "navy": "#192e76", "purple": "#702982", "red": "#ac3326", "orange": "#c05500",
    "green": "#289f5b", "sky": "#3eaedf", "gold": "#ebb334",
    "black": "#000000", "ink": "#3c3c3c", "grey": "#7a7a7a", "silver": "#9a9a9a",
    "fill": "#c8c8c8", "guide": "#d1d1d1", "grid": "#e8e8e8", "band": "#8fa8d8", "used": "#7fbf7f",
    "white": "#ffffff",
}
#: the true plant: black, solid, drawn under the models so that their dashes show on it
TRUE_STYLE: dict[str, Any] = {"color": PALETTE["black"], "ls": "-", "lw": 2.2, "zorder": 2}
#: measured data (lines of recorded samples, markers of measured points)
MEASURED_COLOR = PALETTE["ink"]
#: measured samples drawn over a clean (noise-free) trace
OVER_CLEAN_COLOR = PALETTE["orange"]
#: a setpoint or reference line
SETPOINT_STYLE: dict[str, Any] = {"color": PALETTE["grey"], "ls": (0, (1, 1.5)), "lw": 1.2}
#: actuator limits
LIMIT_STYLE: dict[str, Any] = {"color": PALETTE["silver"], "ls": (0, (8, 2, 1, 2)), "lw": 1.1}
#: the axes through the origin, and grid lines
ZERO_STYLE: dict[str, Any] = {"color": PALETTE["guide"], "lw": 0.6, "zorder": 0}
GRID_STYLE: dict[str, Any] = {"color": PALETTE["grid"], "lw": 0.6}
#: a warning drawn inside a panel (e.g. a loop unstable on the true plant)
ALERT_COLOR = PALETTE["red"]
#: a measured point: the describing function's -1/N(a), a star (unmistakable in greyscale)
POINT_STYLE: dict[str, Any] = {"marker": "*", "ms": 15, "color": PALETTE["gold"],
                               "mec": PALETTE["black"], "mew": 1.0, "ls": "none"}
#: measured harmonics G(jkw0): open circles with a heavy edge
HARMONIC_STYLE: dict[str, Any] = {"marker": "o", "ms": 7.5, "mfc": PALETTE["white"],
                                  "mec": PALETTE["ink"], "mew": 1.6, "ls": "none"}
#: the critical point (-1, 0)
CRITICAL_STYLE: dict[str, Any] = {"marker": "P", "ms": 10, "color": PALETTE["black"], "ls": "none"}
#: switches of the relay: up and down triangles
SWITCH_UP: dict[str, Any] = {"marker": "^", "color": PALETTE["orange"], "ms": 5.5, "ls": "none",
                             "mec": "#5a2800", "mew": 0.6}
SWITCH_DOWN: dict[str, Any] = {"marker": "v", "color": PALETTE["sky"], "ms": 5.5, "ls": "none",
                               "mec": "#0b3a52", "mew": 0.6}

#: identification method -> colour and dash (lightness L* 22, 31, 40, 49, 58, 67, 76)
METHOD_STYLES: dict[str, dict[str, Any]] = {
    "df": {"color": PALETTE["navy"], "ls": (0, (6, 2))},
    "df-thesis": {"color": PALETTE["purple"], "ls": (0, (1, 1.3))},
    "exact": {"color": PALETTE["red"], "ls": (0, (7, 2, 1.5, 2))},
    "harmonic": {"color": PALETTE["orange"], "ls": (0, (12, 3))},
    "fit": {"color": PALETTE["green"], "ls": (0, (3, 1.5, 1, 1.5, 1, 1.5))},
    "auto": {"color": PALETTE["sky"], "ls": (0, (2.5, 2.5))},
    "ml": {"color": PALETTE["gold"], "ls": (0, (9, 2, 3, 2))},
}
_CYCLE = tuple(METHOD_STYLES.values())


def style_for(name: str, index: int = 0) -> dict[str, Any]:
    """Line keyword arguments of a series: the method's own style, or the `index`-th of the cycle.

    Labels such as ``'auto = harmonic'`` or ``'exact: FOPDT K=1'`` take the style of their
    first word's method.
    """
    key = name.split(":")[0].split("=")[0].strip()
    base = METHOD_STYLES.get(key, _CYCLE[index % len(_CYCLE)])
    return {"lw": 1.6, "zorder": 3, **base}


def lightness(color: Any) -> float:
    """CIE 1976 lightness ``L*`` (0 black .. 100 white) of a matplotlib colour: its grey level."""
    from matplotlib.colors import to_rgb

    def linear(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(c) for c in to_rgb(color))
    y = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return 116.0 * y ** (1.0 / 3.0) - 16.0 if y > 216.0 / 24389.0 else y * 24389.0 / 27.0


def axis_label(quantity: str, unit: str | None) -> str:
    """``'quantity [unit]'``; an unknown unit shows as :data:`UNKNOWN_UNIT`."""
    return f"{quantity} [{unit or UNKNOWN_UNIT}]"


def ratio_unit(num: str | None, den: str | None) -> str:
    """The unit of ``num / den`` (a gain ``y/u``); :data:`UNKNOWN_UNIT` when either is unknown."""
    if not num or not den:
        return UNKNOWN_UNIT
    if num == den:
        return f"{num}/{den}"
    return f"{num}/{den}" if " " not in den else f"{num}/({den})"


def new_figure(size: str | tuple[float, float] = "wide") -> Any:
    """A :class:`matplotlib.figure.Figure` at :data:`DPI` with an Agg canvas, not known to pyplot.

    Parameters
    ----------
    size : str or (float, float)
        A key of :data:`SIZES`, or (width, height) in inches.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = SIZES[size] if isinstance(size, str) else size
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def figure_with_axes(ax: Any = None, size: str | tuple[float, float] = "wide"
                     ) -> tuple[Any, Any, bool]:
    """``(figure, axes, made)``: the caller's `ax` and its figure, or a new figure of `size`
    with one axes (``made`` True: the plot may lay the figure out and add its legend)."""
    if ax is not None:
        return figure_of(ax), ax, False
    fig = new_figure(size)
    return fig, fig.subplots(), True


def record_axes(fig: Any, *, width_ratios: tuple[float, float] = (2.6, 1.0)) -> tuple[Any, ...]:
    """The four axes of a record beside one period of it: ``(y, u, y detail, u detail)``.

    Left: ``y`` over ``u`` sharing the time axis; right: a detail sharing the left's
    vertical scales (the same units, the same levels).
    """
    grid = fig.add_gridspec(2, 2, width_ratios=width_ratios, height_ratios=(1.6, 1.0))
    ax_y = fig.add_subplot(grid[0, 0])
    ax_u = fig.add_subplot(grid[1, 0], sharex=ax_y)
    ax_dy = fig.add_subplot(grid[0, 1], sharey=ax_y)
    ax_du = fig.add_subplot(grid[1, 1], sharex=ax_dy, sharey=ax_u)
    return ax_y, ax_u, ax_dy, ax_du


def figure_of(ax: Any) -> Any:
    """The top-level Figure an Axes belongs to (also when it sits in a SubFigure)."""
    try:
        return ax.get_figure(root=True)
    except TypeError:  # matplotlib < 3.10
        fig = ax.figure
        return getattr(fig, "figure", fig) or fig


def legend_below(fig: Any, axes: Iterable[Any] | None = None, *, ncol: int | None = None,
                 handles: Sequence[Any] | None = None, labels: Sequence[str] | None = None,
                 top: float = 1.0, tight: bool = True) -> Any:
    """One legend for the whole figure, below the axes (never over the data); lay out the rest.

    The legend's height is measured with the figure's renderer and the axes are laid
    out (tight layout) in the space above it.

    Parameters
    ----------
    fig : Figure
    axes : iterable of Axes, optional
        Where to collect the labelled artists (default all axes of `fig`); duplicates
        of a label are shown once.
    ncol : int, optional
        Columns; default from the longest label (1 to 3).
    handles, labels : sequence, optional
        Explicit entries instead of collecting them.
    top : float
        Upper edge (figure fraction) of the area the axes are laid out in.
    tight : bool
        Lay the axes out with matplotlib's tight layout above the legend; with False the
        caller places them (:func:`legend_height` gives the room the legend takes).

    Returns
    -------
    matplotlib.legend.Legend or None
        None when there is nothing to show (the layout is still done).
    """
    if handles is None:
        seen: dict[str, Any] = {}
        for ax in (fig.axes if axes is None else axes):
            for h, lb in zip(*ax.get_legend_handles_labels(), strict=True):
                seen.setdefault(lb, h)
        labels, handles = list(seen), list(seen.values())
    labels = list(labels or ())
    bottom = 0.0
    legend = None
    if handles:
        if ncol is None:
            longest = max(len(lb) for lb in labels)
            ncol = 1 if longest > 60 else 2 if longest > 34 else 3
        ncol = max(1, min(ncol, len(handles)))
        legend = fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                            ncol=ncol, fontsize="small", frameon=False, handlelength=3.2,
                            columnspacing=1.6)
        bottom = legend_height(fig, legend) + 0.01
    if tight:
        fig.tight_layout(rect=(0.0, min(bottom, 0.6), 1.0, top), pad=0.6, h_pad=0.9, w_pad=1.0)
    return legend


def legend_height(fig: Any, legend: Any) -> float:
    """Height of `legend` as a fraction of the figure's height (0 for no legend)."""
    if legend is None:
        return 0.0
    return float(legend.get_window_extent(fig.canvas.get_renderer()).height / fig.bbox.height)


def finite_range(values: Iterable[float]) -> tuple[float, float]:
    """(min, max) of the finite `values`; (nan, nan) when there is none."""
    vals = [float(v) for v in values if math.isfinite(float(v))]
    return (min(vals), max(vals)) if vals else (math.nan, math.nan)


def units_of(units: Mapping[str, str] | None, name: str) -> str | None:
    """The unit of signal `name` in a ``{'t': 's', 'y': '°C', 'u': '%'}`` mapping (None: unknown)."""
    if not units:
        return None
    value = units.get(name)
    return str(value) if value else None
