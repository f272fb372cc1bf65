"""Plots of relay experiments (matplotlib imported lazily; never ``plt.show()``)."""

from __future__ import annotations

from typing import Any


def plot_experiment(exp: Any, *, ax: Any = None) -> Any:
    """Plot ``y`` (and ``y_true``) over ``u`` for a relay experiment; return the figure."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 5), layout="constrained")
    else:
        ax_y = ax
        fig = ax.figure
        ax_u = ax_y.twinx()
    ax_y.plot(exp.t, exp.y, lw=0.8, label="y (measured)")
    if getattr(exp, "y_true", None) is not None and exp.settings.noise_std > 0:
        ax_y.plot(exp.t, exp.y_true, lw=0.8, label="y (true)")
    ax_y.plot(exp.t, exp.r, "k--", lw=0.6, label="r")
    ax_y.set_ylabel("output y")
    ax_y.legend(loc="upper right", fontsize="small")
    ax_u.step(exp.t, exp.u, where="post", color="C3", lw=0.8)
    ax_u.set_ylabel("input u")
    ax_u.set_xlabel("time [s]")
    ax_y.set_title(f"relay experiment on {exp.plant.spec}")
    return fig
