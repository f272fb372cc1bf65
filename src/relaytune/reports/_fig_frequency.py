"""The report's frequency-domain figures: Nyquist with the relay's ``-1/N`` locus, and Bode.

The frequency grids are public (:func:`nyquist_frequencies`, :func:`bode_frequencies`) so
that a figure's data can be checked against the plant it claims to show; so are the
geometry helpers (:func:`describing_locus`, :func:`nyquist_view`, :func:`zoom_box`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._style import (
    CRITICAL_STYLE,
    GRID_STYLE,
    HARMONIC_STYLE,
    MEASURED_COLOR,
    PALETTE,
    POINT_STYLE,
    SETPOINT_STYLE,
    TRUE_STYLE,
    ZERO_STYLE,
    axis_label,
    legend_below,
    new_figure,
    style_for,
)
from relaytune.exceptions import NoCrossoverError
from relaytune.identification import describing_function
from relaytune.plants import Plant
from relaytune.reports._figure_common import (
    TRUE_LABEL,
    gain_unit,
    measured_harmonics,
    model_label,
    models,
)
from relaytune.reports.analysis import Analysis

__all__ = [
    "bode_frequencies",
    "describing_locus",
    "harmonic_phases",
    "measured_point",
    "nyquist_frequencies",
    "nyquist_view",
    "plot_bode",
    "plot_nyquist",
    "zoom_box",
]

_LOCUS = {"color": PALETTE["grey"], "lw": 1.4, "ls": "-"}


def nyquist_frequencies(analysis: Analysis, n: int = 600) -> NDArray[np.float64]:
    """Frequencies (rad/s) of the Nyquist curves: ``w0/50 .. 8 w0`` (the oscillation ``w0``
    and its measured harmonics up to the 7th)."""
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    return np.geomspace(w0 / 50.0, 8.0 * w0, n)


def bode_frequencies(analysis: Analysis, n: int = 600) -> NDArray[np.float64]:
    """Frequencies (rad/s) of the Bode plot: ``w0/100 .. 20 w0``."""
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    return np.geomspace(w0 / 100.0, 20.0 * w0, n)


def _relay_eps(analysis: Analysis) -> float:
    lc = analysis.limit_cycle
    eps = float(lc.hysteresis) if math.isfinite(lc.hysteresis) else 0.0
    return min(max(eps, 0.0), 0.99 * lc.amplitude)


def measured_point(analysis: Analysis) -> complex:
    """The describing-function point ``-1/N(a)`` of the measured cycle.

    ``N = 4h/(pi a)`` for an ideal relay; with hysteresis the complex DF
    ``(4h/(pi a))(sqrt(1 - (eps/a)^2) - j eps/a)``, using the measured effective
    switching level ``eps``.
    """
    lc = analysis.limit_cycle
    return -1.0 / describing_function(lc.relay_amplitude, lc.amplitude, _relay_eps(analysis))


def describing_locus(analysis: Analysis) -> float:
    """Imaginary part of the relay's ``-1/N(a)`` locus, a half-line ``Re <= 0``.

    ``-1/N(a) = -(pi/4h)(sqrt(a^2 - eps^2) + j eps)`` for ``a >= eps``: a horizontal line at
    ``Im = -pi eps/(4h)`` (the negative real axis for an ideal relay, ``eps = 0``).
    """
    lc = analysis.limit_cycle
    return -math.pi * _relay_eps(analysis) / (4.0 * lc.relay_amplitude)


def _curves(analysis: Analysis, w: NDArray[np.float64]) -> dict[str, NDArray[np.complex128]]:
    out = {f"{k}: {model_label(r)}": r.model.frequency_response(w) for k, r in models(analysis).items()}
    if analysis.true_plant is not None:
        out[TRUE_LABEL] = analysis.true_plant.frequency_response(w)
    return out


def _bbox(z: Any) -> tuple[float, float, float, float]:
    z = np.asarray(z, dtype=complex).ravel()
    z = z[np.isfinite(z)]
    return float(z.real.min()), float(z.real.max()), float(z.imag.min()), float(z.imag.max())


def _union(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


def nyquist_view(analysis: Analysis, w: NDArray[np.float64] | None = None
                 ) -> tuple[tuple[float, float], tuple[float, float], bool]:
    """Axis limits of the Nyquist overview and whether ``(-1, 0)`` is inside them.

    The view holds the measured ``-1/N``, the measured harmonics, the origin and every
    curve from ``w0/3`` up (the critical region). A curve's low-frequency part is added
    only if it stays within three times that region, so an integrator's tail (``Im -> -inf``)
    cannot squash the intersection; ``(-1, 0)`` is added when it lies within 1.5 region
    widths.
    """
    w = nyquist_frequencies(analysis) if w is None else w
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    p = measured_point(analysis)
    pts = [p, 0j, complex(0.0, describing_locus(analysis))]
    pts += [h.G for h in measured_harmonics(analysis) if abs(h.G) < 4.0 * abs(p)]
    box = _bbox(pts)
    curves = _curves(analysis, w)
    for g in curves.values():
        box = _union(box, _bbox(g[w >= w0 / 3.0]))
    span = max(box[1] - box[0], box[3] - box[2], 1e-12)
    for g in curves.values():
        full = _bbox(g)
        if max(full[1] - full[0], full[3] - full[2]) <= 3.0 * span:
            box = _union(box, full)
    span = max(box[1] - box[0], box[3] - box[2], 1e-12)
    with_critical = box[0] - 1.0 >= -1.5 * span
    if with_critical:
        box = _union(box, (-1.0, -1.0, 0.0, 0.0))
    pad = 0.08 * max(box[1] - box[0], box[3] - box[2], 1e-12)
    return (box[0] - pad, box[1] + pad), (box[2] - pad, box[3] + pad), with_critical


def zoom_box(analysis: Analysis, w: NDArray[np.float64] | None = None
             ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Limits of the zoom on the intersection: a square around the measured ``-1/N`` that holds
    the nearest point of every curve (half-width 12 % to 60 % of ``|-1/N|``)."""
    w = nyquist_frequencies(analysis) if w is None else w
    p = measured_point(analysis)
    near = [float(np.min(np.abs(g[np.isfinite(g)] - p))) for g in _curves(analysis, w).values()]
    hs = measured_harmonics(analysis)
    if hs:
        near.append(abs(hs[0].G - p))
    r = abs(p)
    half = min(max(1.6 * max(near, default=0.0), 0.12 * r), 0.6 * r)
    return (p.real - half, p.real + half), (p.imag - half, p.imag + half)


def _equal_aspect(ax: Any) -> None:
    """Widen the x or y limits so that one unit is as long on both axes (the box stays fixed)."""
    pos = ax.get_position()
    fw, fh = ax.get_figure().get_size_inches()
    ratio = (pos.width * fw) / (pos.height * fh)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    dx, dy = x1 - x0, y1 - y0
    if dx / dy < ratio:
        grow = 0.5 * (dy * ratio - dx)
        ax.set_xlim(x0 - grow, x1 + grow)
    else:
        grow = 0.5 * (dx / ratio - dy)
        ax.set_ylim(y0 - grow, y1 + grow)


def _label_harmonics(ax: Any, analysis: Analysis) -> None:
    """Write k next to each measured harmonic inside the view, skipping labels that would touch."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    placed: list[tuple[float, float]] = []
    for h in measured_harmonics(analysis):
        x, y = (h.G.real - x0) / (x1 - x0), (h.G.imag - y0) / (y1 - y0)
        if not (0.0 <= x <= 0.95 and 0.0 <= y <= 0.95):
            continue
        if any(abs(x - a) < 0.1 and abs(y - b) < 0.05 for a, b in placed):
            continue
        placed.append((x, y))
        ax.annotate(f"k={h.k}", (h.G.real, h.G.imag), xytext=(6, 5), textcoords="offset points",
                    fontsize="small", color=MEASURED_COLOR)


def _draw_nyquist(ax: Any, analysis: Analysis, w: NDArray[np.float64]) -> None:
    for i, (label, g) in enumerate(_curves(analysis, w).items()):
        style = TRUE_STYLE if label == TRUE_LABEL else style_for(label, i)
        ax.plot(g.real, g.imag, label=label, gid=label.split(":")[0], **style)
    lc = analysis.limit_cycle
    im = describing_locus(analysis)
    eps = _relay_eps(analysis)
    far = -1e6 * max(abs(measured_point(analysis)), 1.0)
    what = (f"−1/N(a) locus, hysteresis relay (h = {lc.relay_amplitude:.4g}, ε = {eps:.3g})" if eps > 0
            else f"−1/N(a) locus, ideal relay (h = {lc.relay_amplitude:.4g})")
    ax.plot([far, 0.0], [im, im], label=what, gid="locus", zorder=1, **_LOCUS)
    p = measured_point(analysis)
    ax.plot([p.real], [p.imag], label=f"measured −1/N(a), a = {lc.amplitude:.4g}", gid="measured",
            zorder=6, **POINT_STYLE)
    hs = measured_harmonics(analysis)
    if hs:
        ax.plot([h.G.real for h in hs], [h.G.imag for h in hs], zorder=5, gid="harmonics",
                label="measured G(jkω0) = Y_k/U_k, k = " + ", ".join(str(h.k) for h in hs),
                **HARMONIC_STYLE)
    ax.plot([-1.0], [0.0], label="(−1, 0)", gid="critical", zorder=6, **CRITICAL_STYLE)
    ax.axhline(0.0, **ZERO_STYLE)
    ax.axvline(0.0, **ZERO_STYLE)


def plot_nyquist(analysis: Analysis) -> Any:
    """Nyquist curves of every identified model and the true plant, with the relay's ``-1/N``
    locus, the measured ``-1/N(a)`` and harmonics, ``(-1, 0)``, and a zoom on the intersection.

    The overview is clipped to the critical region (:func:`nyquist_view`); the right panel
    zooms on the measured point (:func:`zoom_box`), and a rectangle in the overview shows
    where.
    """
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import MaxNLocator

    w = nyquist_frequencies(analysis)
    unit = gain_unit(analysis)
    fig = new_figure("nyquist")
    xlim, ylim, with_critical = nyquist_view(analysis, w)
    # the overview as wide as its data want (the zoom is square), within 45-68 % of the width
    aspect = (xlim[1] - xlim[0]) / (ylim[1] - ylim[0])
    share = min(max(aspect * 4.3 / 7.4, 0.45), 0.68)
    ax, zoom = fig.subplots(1, 2, width_ratios=(share, 1.0 - share))
    _draw_nyquist(ax, analysis, w)
    _draw_nyquist(zoom, analysis, w)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    zx, zy = zoom_box(analysis, w)
    zoom.set_xlim(*zx)
    zoom.set_ylim(*zy)
    for a in (ax, zoom):
        a.set_xlabel(axis_label("Re G(jω)", unit))
        for axis in (a.xaxis, a.yaxis):
            axis.set_major_locator(MaxNLocator(5))
    ax.set_ylabel(axis_label("Im G(jω)", unit))
    if not with_critical:
        ax.annotate("(−1, 0) is off scale to the left", xy=(0.0, 0.03), xycoords="axes fraction",
                    xytext=(28, 0), textcoords="offset points", fontsize="small", va="center",
                    arrowprops={"arrowstyle": "->", "color": PALETTE["ink"]}, zorder=8,
                    bbox={"facecolor": PALETTE["white"], "edgecolor": "none", "alpha": 0.85, "pad": 1})
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    ax.set_title(f"G(jω), ω = {w0 / 50:.3g} to {8 * w0:.3g} rad/s", fontsize="medium")
    zoom.set_title("zoom on the intersection", fontsize="medium")
    legend_below(fig, [ax], ncol=2)
    for a in (ax, zoom):
        _equal_aspect(a)
        _label_harmonics(a, analysis)
    (zx0, zx1), (zy0, zy1) = zoom.get_xlim(), zoom.get_ylim()
    ax.add_patch(Rectangle((zx0, zy0), zx1 - zx0, zy1 - zy0, fill=False, edgecolor=PALETTE["ink"], lw=1.0,
                           zorder=7, gid="zoom-box"))
    return fig


def _phase_limits(phases: list[NDArray[np.float64]]) -> tuple[float, float]:
    lo = min(float(np.nanmin(p)) for p in phases) if phases else -180.0
    hi = max(float(np.nanmax(p)) for p in phases) if phases else 0.0
    bottom = max(90.0 * math.floor(min(lo, -200.0) / 90.0), -540.0)
    top = 90.0 * math.ceil(max(hi, 0.0) / 90.0) + 20.0
    return bottom, top


def _crossover(plant: Plant) -> float | None:
    try:
        w = float(plant.phase_crossover())
    except NoCrossoverError:
        return None
    return w if math.isfinite(w) and w > 0 else None


def plot_bode(analysis: Analysis) -> Any:
    """Bode magnitude and phase (dead time exact) of the models and the true plant, with the
    measured harmonics, the -180° line and the phase crossovers ``w180`` (``Pu = 2 pi/w180``)."""
    w = bode_frequencies(analysis)
    unit = gain_unit(analysis)
    fig = new_figure("tall")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    curves: dict[str, Plant] = {f"{k}: {model_label(r)}": r.model for k, r in models(analysis).items()}
    if analysis.true_plant is not None:
        curves[TRUE_LABEL] = analysis.true_plant
    phases = []
    for i, (label, plant) in enumerate(curves.items()):
        g = plant.frequency_response(w)
        style = TRUE_STYLE if label == TRUE_LABEL else style_for(label, i)
        phase = np.degrees(np.unwrap(np.angle(g)))
        phases.append(phase)
        ax_m.loglog(w, np.abs(g), label=label, gid=label.split(":")[0], **style)
        ax_p.semilogx(w, phase, gid=label.split(":")[0], **style)
    _bode_measured(ax_m, ax_p, analysis, w, curves)
    _bode_crossovers(ax_m, ax_p, analysis)
    ax_p.axhline(-180.0, label="−180°", gid="minus180", **SETPOINT_STYLE)
    bottom, top = _phase_limits(phases)
    ax_p.set_ylim(bottom, top)
    step = 90.0 if top - bottom <= 540.0 else 180.0
    ax_p.set_yticks(np.arange(math.ceil(bottom / step) * step, top, step))
    ax_m.set_ylabel(axis_label("|G(jω)|", unit))
    ax_p.set_ylabel(axis_label("phase of G(jω)", "°"))
    ax_p.set_xlabel(axis_label("angular frequency ω", "rad/s"))
    ax_p.set_xlim(w[0], w[-1])
    for a in (ax_m, ax_p):
        a.grid(True, which="major", **GRID_STYLE)
    ax_m.set_title("Bode plot (dead time exact)", fontsize="medium")
    legend_below(fig, ncol=2)
    return fig


def _bode_measured(ax_m: Any, ax_p: Any, analysis: Analysis, w: NDArray[np.float64],
                   curves: dict[str, Plant]) -> None:
    pts = measured_harmonics(analysis)
    if not pts:
        return
    ax_m.loglog([h.omega for h in pts], [abs(h.G) for h in pts], zorder=5, gid="harmonics",
                label="measured G(jkω0), k = " + ", ".join(str(h.k) for h in pts), **HARMONIC_STYLE)
    ref = analysis.model if analysis.successful_identifications() else next(iter(curves.values()), None)
    ax_p.semilogx([h.omega for h in pts], harmonic_phases(pts, ref, w), zorder=5, gid="harmonics",
                  **HARMONIC_STYLE)


def harmonic_phases(harmonics: list[Any], reference: Plant | None,
                    w: NDArray[np.float64]) -> list[float]:
    """Phases (degrees) of measured harmonics, each on a branch a lag-and-delay plant can have.

    A measurement gives the phase only modulo 360°. The fundamental goes on the branch of
    `reference`'s unwrapped phase (near -180° there, so the branch is not in doubt); each
    higher harmonic on the first branch below the one before it, as the phase of a plant
    with lags and dead time falls monotonically (less than 360° from one measured
    harmonic to the next as long as ``w0 D < pi``).
    """
    out: list[float] = []
    for h in harmonics:
        raw = math.degrees(math.atan2(h.G.imag, h.G.real))
        if not out:
            if reference is None:
                out.append(raw)
                continue
            ref_phase = np.degrees(np.unwrap(np.angle(reference.frequency_response(w))))
            target = float(np.interp(h.omega, w, ref_phase))
            out.append(raw + 360.0 * round((target - raw) / 360.0))
        else:
            out.append(out[-1] - (out[-1] - raw) % 360.0)
    return out


def _bode_crossovers(ax_m: Any, ax_p: Any, analysis: Analysis) -> None:
    marks = [(f"ω180 of the model ({analysis.recommended_method})", analysis.model,
              {**style_for(analysis.recommended_method), "lw": 1.0, "zorder": 1})]
    if analysis.true_plant is not None:
        marks.append((f"ω180 of the {TRUE_LABEL}", analysis.true_plant,
                      {"color": PALETTE["black"], "ls": (0, (1, 1.2)), "lw": 1.2, "zorder": 1}))
    for what, plant, style in marks:
        w180 = _crossover(plant)
        if w180 is None:
            continue
        label = f"{what} = {w180:.4g} rad/s, Pu = {2 * math.pi / w180:.4g} s"
        for a in (ax_m, ax_p):
            a.axvline(w180, label=label if a is ax_m else None, gid="w180", **style)
        ax_p.plot([w180], [-180.0], "o", ms=5, color=style["color"], zorder=6)
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    for a in (ax_m, ax_p):
        a.axvline(w0, color=PALETTE["grey"], lw=0.8, ls=(0, (3, 3)), zorder=0,
                  label=f"ω0 = 2π/P of the measured cycle = {w0:.4g} rad/s" if a is ax_m else None)
