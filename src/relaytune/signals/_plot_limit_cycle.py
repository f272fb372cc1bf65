"""Plot of a measured limit cycle (matplotlib imported lazily)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plot_limit_cycle"]

_MAX_SWITCH_LINES = 400


def plot_limit_cycle(lc: Any, ax: Any = None) -> Any:
    """``y`` and ``u`` with the used cycles shaded and switches marked; the folded cycle."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig = plt.figure(figsize=(10, 6.5), layout="constrained")
        grid = fig.add_gridspec(2, 2, width_ratios=(3, 1))
        ax_y = fig.add_subplot(grid[0, 0])
        ax_u = fig.add_subplot(grid[1, 0], sharex=ax_y)
        ax_f = fig.add_subplot(grid[:, 1])
    else:
        ax_y, ax_u, ax_f = ax
        fig = ax_y.figure
    s0, s1 = float(lc.cycle_starts[0]), float(lc.cycle_starts[-1])
    if lc.t is not None:
        ax_y.plot(lc.t, lc.y, lw=0.8, color="C0", label="y")
        if lc.u is not None:
            ax_u.plot(lc.t, lc.u, lw=0.8, color="C1", label="u")
    for a in (ax_y, ax_u):
        a.axvspan(s0, s1, color="C2", alpha=0.12, lw=0,
                  label=f"used: {lc.cycles_used} of {lc.cycles_total} cycles")
    sw = lc.switch_times
    if sw.size <= _MAX_SWITCH_LINES:
        for ts in sw:
            ax_u.axvline(ts, color="0.5", lw=0.5, ls=":")
    ax_y.axhline(lc.y_max, color="C3", lw=0.7, ls="--", label=f"folded peak, a = {lc.amplitude:.4g}")
    ax_y.axhline(lc.y_min, color="C3", lw=0.7, ls="--")
    ax_y.set_ylabel("y")
    ax_u.set_ylabel("u")
    ax_u.set_xlabel("t [s]")
    ax_y.legend(loc="upper right", fontsize="small")
    ax_y.set_title(f"P = {lc.period:.5g} s, a = {lc.amplitude:.5g}, noise std = {lc.noise_std:.3g}")
    wf = lc.waveform
    ax_f.fill_between(wf.phase, wf.y - wf.y_std, wf.y + wf.y_std, color="C0", alpha=0.2,
                      lw=0, label="±1 std")
    ax_f.plot(wf.phase, wf.y, color="C0", label="folded y")
    if np.isfinite(wf.u).any():
        ax2 = ax_f.twinx()
        ax2.step(wf.phase, wf.u, color="C1", lw=0.8, where="mid")
        ax2.set_ylabel("folded u")
    ax_f.axvline(lc.half_period_high / lc.period, color="0.5", lw=0.6, ls=":")
    ax_f.set_xlabel("phase (cycles)")
    ax_f.set_ylabel("folded y")
    ax_f.legend(loc="lower left", fontsize="small")
    return fig
