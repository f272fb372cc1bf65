"""Figure of a finished acquisition (matplotlib imported only here)."""

from __future__ import annotations

from typing import Any


def plot_acquisition(acq: Any, ax: Any = None) -> Any:
    """u and y of ``acq.path`` against time, with where and why the run stopped."""
    from relaytune._style import new_figure
    from relaytune.io import read_experiment

    rec = read_experiment(acq.path, check_clipping=False)
    if ax is None:
        # a Figure of its own, not registered with pyplot (a notebook shows it once)
        fig = new_figure("wide")
        fig.set_layout_engine("constrained")
        ay, au = fig.subplots(2, 1, sharex=True)
    else:
        ay, au = ax
        fig = ay.figure
    ay.plot(rec.t, rec.y, lw=0.8, color="C0")
    ay.set_ylabel("y")
    if rec.u is not None:
        au.step(rec.t, rec.u, where="post", lw=0.8, color="C1")
    au.set_ylabel("u")
    au.set_xlabel("t [s]")
    for a in (ay, au):
        a.axvline(acq.duration, color="0.4", lw=0.8, ls="--")
    ay.set_title(f"{acq.info.board}: {acq.samples} samples, stopped: {acq.message or acq.stop_reason}",
                 fontsize=9)
    return fig
