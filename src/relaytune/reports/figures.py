"""The report's figures, each a :class:`matplotlib.figure.Figure` built from an :class:`Analysis`.

Figures are made with ``matplotlib.figure.Figure`` directly, never through pyplot, so
that building a report leaves no global figure state behind, needs no display, and a
notebook shows each figure once. Palette, sizes (8 in wide, 1200 px at 150 dpi) and
labels have one home, :mod:`relaytune._style`: every series is told apart by colour and
dash (greyscale-safe), every axis carries its unit (:mod:`relaytune.reports.units`), and
legends sit below the axes, never on the data. Every curve carries a label naming what
it shows, and a ``gid`` (method, ``'true plant'``, ``'locus'``, ``'<rule>:true:y'``, ...)
so that its data can be checked against the plant it claims to show.

==============================  ======================================================
:func:`plot_data`               the recorded ``y`` (over the noise-free trace) and ``u``
:func:`plot_limit_cycle`        used cycles, switches, switching band, folded cycle
:func:`plot_waveforms`          folded measured cycle with each model's exact cycle
:func:`plot_nyquist`            models vs. true plant, ``-1/N`` locus, zoom
:func:`plot_bode`               magnitude and phase, measured harmonics, ``w180``
:func:`plot_steps`              step responses of the plant and the models
:func:`plot_closed_loop`        set-point steps of every rule, model vs. true plant
:func:`plot_closed_loop_load`   load steps of every rule, model vs. true plant
==============================  ======================================================
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from relaytune.reports._fig_closed_loop import (
    actuator_range,
    closed_loop_candidates,
    plot_closed_loop,
    plot_closed_loop_load,
)
from relaytune.reports._fig_frequency import (
    bode_frequencies,
    describing_locus,
    measured_point,
    nyquist_frequencies,
    nyquist_view,
    plot_bode,
    plot_nyquist,
    zoom_box,
)
from relaytune.reports._fig_time import plot_data, plot_limit_cycle, plot_steps, plot_waveforms
from relaytune.reports._figure_common import TRUE_LABEL, model_label

__all__ = [
    "FIGURES",
    "TRUE_LABEL",
    "actuator_range",
    "bode_frequencies",
    "closed_loop_candidates",
    "describing_locus",
    "measured_point",
    "model_label",
    "nyquist_frequencies",
    "nyquist_view",
    "plot_bode",
    "plot_closed_loop",
    "plot_closed_loop_load",
    "plot_data",
    "plot_limit_cycle",
    "plot_nyquist",
    "plot_steps",
    "plot_waveforms",
    "zoom_box",
]

#: figure name -> function(analysis) -> Figure, in report order
FIGURES: dict[str, Callable[[Any], Any]] = {
    "data": plot_data,
    "limit_cycle": plot_limit_cycle,
    "waveforms": plot_waveforms,
    "nyquist": plot_nyquist,
    "bode": plot_bode,
    "step": plot_steps,
    "closed_loop": plot_closed_loop,
    "closed_loop_load": plot_closed_loop_load,
}
