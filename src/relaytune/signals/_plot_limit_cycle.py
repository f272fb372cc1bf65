"""Plot of a measured limit cycle (matplotlib imported lazily, never through pyplot)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from relaytune._style import (
    MEASURED_COLOR,
    PALETTE,
    SWITCH_DOWN,
    SWITCH_UP,
    axis_label,
    figure_of,
    legend_below,
    new_figure,
    record_axes,
    units_of,
)

__all__ = ["plot_limit_cycle", "switching_band"]

#: above this many switches the record shows too many to mark one by one
_MAX_SWITCH_MARKS = 400
_USED = {"color": PALETTE["used"], "alpha": 0.18, "lw": 0}
_BAND = {"color": PALETTE["band"], "alpha": 0.35, "lw": 0}
_PEAK = {"color": PALETTE["red"], "lw": 0.9, "ls": (0, (5, 2))}


def switching_band(lc: Any) -> tuple[float, float]:
    """(centre, half-width ``eps``) of the band of ``y`` inside which the relay does not switch.

    The centre is the mid-point of the folded (noise-free) ``y`` at the two switches of
    a cycle; the half-width is the measured effective hysteresis ``lc.hysteresis``.
    """
    wf = lc.waveform
    eps = float(lc.hysteresis) if math.isfinite(lc.hysteresis) else 0.0
    phase_low = lc.half_period_high / lc.period
    if wf.phase.size == 0 or not np.isfinite(wf.y).any():
        return float(lc.y_mean), max(eps, 0.0)
    ok = np.isfinite(wf.y)
    at = np.interp([0.0, phase_low], wf.phase[ok], wf.y[ok], period=1.0)
    return float(0.5 * (at[0] + at[1])), max(eps, 0.0)


def _switch_directions(lc: Any) -> np.ndarray:
    """+1 where ``u`` switched high, -1 where it switched low (0 unknown), per switch.

    Without a recorded ``u`` the direction follows from ``y``: the relay switches high
    as ``y`` falls through the band, low as it rises (as the measurement assumes).
    """
    sw = lc.switch_times
    if lc.t is None or sw.size == 0:
        return np.zeros(sw.size)
    idx = np.clip(np.searchsorted(lc.t, sw, side="right"), 0, lc.t.size - 1)
    if lc.u is None:
        lo, hi = np.clip(idx - 3, 0, lc.t.size - 1), np.clip(idx + 3, 0, lc.t.size - 1)
        return -np.sign(lc.y[hi] - lc.y[lo])
    level = lc.relay_bias if math.isfinite(lc.relay_bias) else float(np.median(lc.u))
    return np.sign(lc.u[idx] - level)


def _axes(ax: Any) -> tuple[Any, Any, Any, Any, Any | None]:
    if ax is None:
        fig = new_figure("tall")
        return (fig, *record_axes(fig))
    axes = list(ax)
    if len(axes) not in (3, 4):
        from relaytune.exceptions import InvalidParameterError

        raise InvalidParameterError(
            f"`ax` must be 3 or 4 Axes (y, u, folded y[, folded u]); got {len(axes)}."
        )
    ax_y, ax_u, ax_fy = axes[:3]
    ax_fu = axes[3] if len(axes) == 4 else None
    return figure_of(ax_y), ax_y, ax_u, ax_fy, ax_fu


def plot_limit_cycle(lc: Any, ax: Any = None, *, units: Mapping[str, str] | None = None) -> Any:
    """``y`` and ``u`` over time with the used cycles shaded, every switch marked and the
    switching (hysteresis) band drawn; the folded cycle beside them. Returns the Figure."""
    fig, ax_y, ax_u, ax_fy, ax_fu = _axes(ax)
    yu, uu = units_of(units, "y"), units_of(units, "u")
    centre, eps = switching_band(lc)
    s0, s1 = float(lc.cycle_starts[0]), float(lc.cycle_starts[-1])
    for a in (ax_y, ax_u):
        a.axvspan(s0, s1, **_USED, label=f"cycles used: {lc.cycles_used} of {lc.cycles_total}")
    shown = 0.0 if abs(centre) < 1e-3 * max(abs(lc.amplitude), 1e-300) else centre
    band_label = (f"switching band of the noise-free y: {shown:.4g} ± ε, ε = {eps:.3g}" if eps > 0
                  else f"switching level {shown:.4g} (ideal relay)")
    for a in (ax_y, ax_fy):
        if eps > 0:
            a.axhspan(centre - eps, centre + eps, **_BAND, label=band_label)
        else:
            a.axhline(centre, color=_BAND["color"], lw=1.2, label=band_label)
        a.axhline(lc.y_max, label=f"folded peaks, a = {lc.amplitude:.4g}", **_PEAK)
        a.axhline(lc.y_min, **_PEAK)
    if lc.t is not None:
        ax_y.plot(lc.t, lc.y, lw=0.7, color=MEASURED_COLOR, label="y measured", zorder=3)
        if lc.u is not None:
            ax_u.plot(lc.t, lc.u, lw=0.9, color=MEASURED_COLOR, drawstyle="steps-post",
                      label="u recorded")
    if lc.u is None:
        ax_u.text(0.5, 0.5, "u not recorded", ha="center", va="center", transform=ax_u.transAxes)
    sw = lc.switch_times
    if lc.t is not None and 0 < sw.size <= _MAX_SWITCH_MARKS:
        ys = np.interp(sw, lc.t, lc.y)
        d = _switch_directions(lc)
        ax_y.plot(sw[d > 0], ys[d > 0], **SWITCH_UP, zorder=4, label="switch of u to high")
        ax_y.plot(sw[d < 0], ys[d < 0], **SWITCH_DOWN, zorder=4, label="switch of u to low")
        if (d == 0).any():
            ax_y.plot(sw[d == 0], ys[d == 0], "|", color="k", ms=8, label="switch")
    elif sw.size:
        ax_y.text(0.01, 0.02, f"{sw.size} switches (too many to mark)", transform=ax_y.transAxes,
                  fontsize="small")
    _folded(lc, ax_fy, ax_fu, centre, eps)
    ax_y.set_ylabel(axis_label("output y", yu))
    ax_u.set_ylabel(axis_label("input u", uu))
    ax_u.set_xlabel(axis_label("time t", "s"))
    ax_y.set_title("recorded", fontsize="medium")
    ax_y.tick_params(labelbottom=False)
    unit = f" {yu}" if yu else ""
    fig.suptitle(f"Limit cycle: P = {lc.period:.4g} s, a = {lc.amplitude:.4g}{unit}, "
                 f"noise std {lc.noise_std:.3g}{unit}", fontsize="large")
    if ax is None:
        legend_below(fig, top=0.96)
    return fig


def _folded(lc: Any, ax_fy: Any, ax_fu: Any | None, centre: float, eps: float) -> None:
    wf = lc.waveform
    t = wf.phase * lc.period
    t_low = lc.half_period_high
    ax_fy.fill_between(t, wf.y - wf.y_std, wf.y + wf.y_std, color=PALETTE["silver"], alpha=0.35, lw=0,
                       label="folded y ± 1 std")
    ax_fy.plot(t, wf.y, color=MEASURED_COLOR, lw=1.6, label="folded y (synchronous mean)")
    ax_fy.plot([0.0, lc.period], [centre - eps] * 2, **SWITCH_UP)
    ax_fy.plot([t_low], [centre + eps], **SWITCH_DOWN)
    ax_fy.set_title("one period, folded", fontsize="medium")
    for a in (ax_fy, ax_fu):
        if a is not None:
            a.axvline(t_low, color=PALETTE["grey"], lw=0.7, ls=":")
    ax_fy.tick_params(labelleft=False)
    if ax_fu is None:
        ax_fy.set_xlabel(axis_label("time since the switch to high", "s"))
        return
    ax_fy.tick_params(labelbottom=False)
    if np.isfinite(wf.u).any():
        ax_fu.plot(t, wf.u, color=MEASURED_COLOR, lw=1.2, drawstyle="steps-mid")
    ax_fu.tick_params(labelleft=False)
    ax_fu.set_xlabel(axis_label("time since u switched high", "s"))
    ax_fu.set_xlim(0.0, lc.period)
