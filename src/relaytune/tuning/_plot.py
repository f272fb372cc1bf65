"""Plots of tuning results (matplotlib imported lazily; never ``plt.show()``)."""

from __future__ import annotations

from typing import Any

import numpy as np


def plot_response(resp: Any, *, ax: Any = None) -> Any:
    """One closed-loop response: output (and setpoint) over the controller output."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5), layout="constrained")
    else:
        ax_y, fig = ax, ax.figure
        ax_u = ax_y.twinx()
    ax_y.plot(resp.t, resp.y, lw=1.0, label="y")
    ax_y.plot(resp.t, resp.r, "k--", lw=0.7, label="r")
    ax_y.set_ylabel("output y")
    ax_y.legend(loc="best", fontsize="small")
    ax_u.plot(resp.t, resp.u, color="C3", lw=0.9)
    ax_u.set_ylabel("input u")
    ax_u.set_xlabel("time [s]")
    ax_y.set_title(f"{resp.kind} step of {resp.size:g}")
    return fig


def plot_metrics(metrics: Any, *, ax: Any = None) -> Any:
    """Setpoint and load responses of one :class:`ClosedLoopMetrics`, side by side."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    else:
        axes = np.atleast_1d(ax)
        fig = axes[0].figure
    if not metrics.stable:
        axes[0].text(0.5, 0.5, "closed loop unstable", ha="center", transform=axes[0].transAxes)
        return fig
    for a, resp, label in zip(axes, (metrics.setpoint, metrics.load), ("setpoint", "load"),
                              strict=False):
        a.plot(resp.t, resp.y, lw=1.0, label="y")
        a.plot(resp.t, resp.r, "k--", lw=0.7, label="r")
        a.set_xlabel("time [s]")
        a.set_title(f"{label} step")
    axes[0].set_ylabel("output y")
    axes[0].text(0.98, 0.05, f"overshoot {100 * metrics.overshoot:.1f} %\nIAE {metrics.iae_setpoint:.3g}",
                 ha="right", va="bottom", transform=axes[0].transAxes, fontsize="small")
    if len(axes) > 1:
        axes[1].text(0.98, 0.95, f"IAE {metrics.iae_load:.3g}", ha="right", va="top",
                     transform=axes[1].transAxes, fontsize="small")
    return fig


def plot_nyquist(margins: Any, plant: Any, pid: Any, *, ax: Any = None) -> Any:
    """Nyquist curve of ``L = C G`` with the circle ``|1 + L| = 1/Ms`` around -1."""
    import matplotlib.pyplot as plt

    from relaytune.tuning.robustness import frequency_grid

    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 5), layout="constrained")
    else:
        fig = ax.figure
    w = frequency_grid(plant)
    loop = pid.frequency_response(w) * plant.frequency_response(w)
    keep = np.abs(loop) < 5.0
    ax.plot(loop.real[keep], loop.imag[keep], lw=1.0, label="L(jω)")
    th = np.linspace(0, 2 * np.pi, 200)
    r = 1.0 / margins.ms
    ax.plot(-1 + r * np.cos(th), r * np.sin(th), "C3--", lw=0.8, label=f"Ms = {margins.ms:.2f}")
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-3, 1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(f"gm {margins.gm:.2f}, pm {margins.pm:.0f}°")
    return fig
