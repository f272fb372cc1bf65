"""The one home of how relaytune draws: palette, line styles, sizes, figures, labels, legends.

Every figure of the package (the report's and each result's ``.plot()``) is a
:class:`matplotlib.figure.Figure` made by :func:`new_figure`: never registered with
pyplot, so nothing leaks into a notebook's or a script's global figure list and a
notebook shows each figure once. Sizes are for a 1280 px page at :data:`DPI`
(8 in = 1200 px wide).

Series are told apart by colour *and* dash, so a figure printed in greyscale still
separates them: the method colours have CIE lightnesses ``L*`` 22, 32, ..., 76
(at least 8 apart, :func:`lightness`), the true plant is black and solid, and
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
'#b43628'
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "DIMENSIONLESS",
    "DPI",
    "LIMIT_STYLE",
    "MEASURED_COLOR",
    "METHOD_STYLES",
    "SETPOINT_STYLE",
    "SIZES",
    "TRUE_STYLE",
    "UNKNOWN_UNIT",
    "axis_label",
    "figure_of",
    "finite_range",
    "legend_below",
    "legend_height",
    "lightness",
    "new_figure",
    "ratio_unit",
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

#: the true plant: black, solid, drawn under the models so that their dashes show on it
TRUE_STYLE: dict[str, Any] = {"color": "#000000", "ls": "-", "lw": 2.2, "zorder": 2}
#: measured data (lines of recorded samples, markers of measured points)
MEASURED_COLOR = "#3c3c3c"
#: a setpoint or reference line
SETPOINT_STYLE: dict[str, Any] = {"color": "#7a7a7a", "ls": (0, (1, 1.5)), "lw": 1.2}
#: actuator limits
LIMIT_STYLE: dict[str, Any] = {"color": "#9a9a9a", "ls": (0, (8, 2, 1, 2)), "lw": 1.1}

#: identification method -> colour and dash (lightness L* 22, 32, 42, 52, 60, 68, 76)
METHOD_STYLES: dict[str, dict[str, Any]] = {
    "df": {"color": "#192f76", "ls": (0, (6, 2))},
    "df-thesis": {"color": "#742a86", "ls": (0, (1, 1.3))},
    "exact": {"color": "#b43628", "ls": (0, (7, 2, 1.5, 2))},
    "harmonic": {"color": "#cc5a00", "ls": (0, (12, 3))},
    "fit": {"color": "#34a464", "ls": (0, (3, 1.5, 1, 1.5, 1, 1.5))},
    "auto": {"color": "#43b1e0", "ls": (0, (2.5, 2.5))},
    "ml": {"color": "#ebb233", "ls": (0, (9, 2, 3, 2))},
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
