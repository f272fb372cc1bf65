"""The report's figures, each a :class:`matplotlib.figure.Figure` built from an :class:`Analysis`.

Figures are made with ``matplotlib.figure.Figure`` directly, not through pyplot,
so that building a report leaves no global figure state behind (and needs no
display). Every curve carries a label naming what it shows; the frequency grids
are public (:func:`nyquist_frequencies`, :func:`bode_frequencies`) so that the data
of a figure can be checked against the plant it claims to show.

=============================  ======================================================
:func:`plot_data`              the recorded ``y`` and ``u``
:func:`plot_limit_cycle`       the measured cycle (used cycles, switches, folded)
:func:`plot_waveforms`         folded measured cycle with each model's exact cycle
:func:`plot_nyquist`           models vs. true plant, measured ``-1/N`` and harmonics
:func:`plot_bode`              magnitude and phase, measured harmonics
:func:`plot_steps`             step responses of the plant and the models
:func:`plot_closed_loop`       setpoint and load responses of the candidate tunings
=============================  ======================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import RelayTuneError
from relaytune.identification import describing_function, predict_limit_cycle
from relaytune.plants import Plant, step_response
from relaytune.relay import Relay
from relaytune.reports.analysis import BASELINE, Analysis, operating_output

__all__ = [
    "FIGURES",
    "bode_frequencies",
    "closed_loop_candidates",
    "measured_point",
    "model_label",
    "nyquist_frequencies",
    "plot_bode",
    "plot_closed_loop",
    "plot_data",
    "plot_limit_cycle",
    "plot_nyquist",
    "plot_steps",
    "plot_waveforms",
]

#: label of the true plant's curves
TRUE_LABEL = "true plant"
#: tunings shown in the closed-loop figure, when they exist
CANDIDATE_RULES = ("auto", "simc", "amigo", "zn", BASELINE)


def _figure(*, size: tuple[float, float] = (8.0, 5.0)) -> Any:
    from matplotlib.figure import Figure

    # fixed margins: constrained layout would double the cost of rendering a report
    fig = Figure(figsize=size)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.1, top=0.91, hspace=0.3, wspace=0.25)
    return fig


def nyquist_frequencies(analysis: Analysis, n: int = 600) -> NDArray[np.float64]:
    """Frequencies (rad/s) of the Nyquist curves: ``w0/50 .. 8 w0`` (the oscillation ``w0``
    and its measured harmonics up to the 7th)."""
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    return np.geomspace(w0 / 50.0, 8.0 * w0, n)


def bode_frequencies(analysis: Analysis, n: int = 600) -> NDArray[np.float64]:
    """Frequencies (rad/s) of the Bode plot: ``w0/100 .. 20 w0``."""
    w0 = 2.0 * math.pi / analysis.limit_cycle.period
    return np.geomspace(w0 / 100.0, 20.0 * w0, n)


def measured_point(analysis: Analysis) -> complex:
    """The describing-function point ``-1/N(a)`` of the measured cycle.

    ``N = 4h/(pi a)`` for an ideal relay; with hysteresis the complex DF
    ``(4h/(pi a))(sqrt(1 - (eps/a)^2) - j eps/a)``, using the measured effective
    switching level ``eps``.
    """
    lc = analysis.limit_cycle
    eps = float(lc.hysteresis) if math.isfinite(lc.hysteresis) else 0.0
    eps = min(max(eps, 0.0), 0.99 * lc.amplitude)
    return -1.0 / describing_function(lc.relay_amplitude, lc.amplitude, eps)


#: harmonics whose input |U_k| is below this fraction of |U_1| are not shown (noise over ~0)
MIN_HARMONIC_INPUT = 0.05


def _measured_harmonics(analysis: Analysis) -> list[Any]:
    hs = analysis.limit_cycle.harmonics
    u1 = abs(hs[0].U) if hs else 0.0
    # even harmonics of a (nearly) symmetric relay have U_k ~ 0: their G = Y/U is noise
    return [h for h in hs if np.isfinite(h.G.real) and np.isfinite(h.G.imag)
            and abs(h.U) > MIN_HARMONIC_INPUT * u1]


def model_label(res: Any) -> str:
    """Short label of an identified model: its structure and parameters to 4 digits."""
    params = ", ".join(f"{k}={v:.4g}" for k, v in res.parameters.items())
    return f"{res.structure.upper()} {params}"


def _models(analysis: Analysis) -> dict[str, Any]:
    """method -> Identification, one entry per distinct model ('auto' shown as 'auto = harmonic')."""
    out: dict[str, Any] = {}
    for key, res in analysis.successful_identifications().items():
        label = key if res.method == key else f"{key} = {res.method}"
        if key == "auto" and any(res.model == r.model for r in out.values()):
            continue  # the same curve as the method 'auto' chose
        out[label] = res
    return out


def plot_data(analysis: Analysis) -> Any:
    """The recorded output ``y`` (and the relay output ``u``) against time."""
    rec = analysis.recording
    fig = _figure(size=(9.0, 5.0))
    ax_y, ax_u = fig.subplots(2, 1, sharex=True)
    ax_y.plot(rec.t, rec.y, lw=0.7, label="y (measured)")
    if rec.y_true is not None:
        ax_y.plot(rec.t, rec.y_true, lw=0.7, label="y (noise-free)")
    ax_y.set_ylabel("y")
    ax_y.legend(loc="upper right")
    if rec.u is not None:
        ax_u.plot(rec.t, rec.u, lw=0.7, color="C1", label="u (relay)")
        ax_u.legend(loc="upper right")
    ax_u.set_ylabel("u")
    ax_u.set_xlabel("time [s]")
    fig.suptitle(f"Recorded experiment: {rec.t.size} samples")
    return fig


def plot_limit_cycle(analysis: Analysis) -> Any:
    """The measured limit cycle: used cycles shaded, switches marked, the folded cycle."""
    fig = _figure(size=(10.0, 6.0))
    grid = fig.add_gridspec(2, 2, width_ratios=(3, 1), left=0.08, right=0.92, wspace=0.4, hspace=0.3)
    ax_y = fig.add_subplot(grid[0, 0])
    ax_u = fig.add_subplot(grid[1, 0], sharex=ax_y)
    ax_f = fig.add_subplot(grid[:, 1])
    analysis.limit_cycle.plot(ax=(ax_y, ax_u, ax_f))
    return fig


def _predicted(plant: Plant, relay: dict[str, float], lc: Any) -> Any:
    r = Relay(amplitude=relay.get("amplitude", lc.relay_amplitude),
              hysteresis=max(relay.get("hysteresis", 0.0), 0.0), bias=relay.get("bias", 0.0))
    return predict_limit_cycle(plant, r, period_guess=lc.period)


def plot_waveforms(analysis: Analysis) -> Any:
    """The folded (synchronously averaged) measured cycle with each model's exact limit cycle.

    Time runs from the switch of ``u`` to high; the measured output is shown as a
    deviation from the operating point, like the models' predictions
    (:func:`relaytune.identification.predict_limit_cycle`).
    """
    lc = analysis.limit_cycle
    y0 = operating_output(analysis)
    fig = _figure()
    ax = fig.subplots()
    wf = lc.waveform
    t_meas = wf.phase * lc.period
    ax.fill_between(t_meas, wf.y - y0 - wf.y_std, wf.y - y0 + wf.y_std, color="0.85",
                    label="measured ± 1 std")
    ax.plot(t_meas, wf.y - y0, color="k", lw=2.0, label="measured (folded)")
    curves: dict[str, Any] = dict(_models(analysis))
    if analysis.true_plant is not None:
        curves[TRUE_LABEL] = analysis.true_plant
    for label, obj in curves.items():
        plant = obj if isinstance(obj, Plant) else obj.model
        relay = analysis.identification.relay if isinstance(obj, Plant) else obj.relay
        try:
            pc = _predicted(plant, relay, lc)
        except RelayTuneError:
            continue
        # predicted time 0 is the switch to low; shift to the switch to high
        t = np.mod(pc.t - pc.half_period_low, pc.period)
        order = np.argsort(t)
        style = {"ls": "--", "color": "C3"} if label == TRUE_LABEL else {}
        ax.plot(t[order], pc.y[order], lw=1.2, label=f"{label} (period {pc.period:.4g} s)", **style)
    ax.set_xlabel("time since the relay switched high [s]")
    ax.set_ylabel("y - y0")
    ax.set_title(f"Limit cycle: measured period {lc.period:.4g} s, amplitude {lc.amplitude:.4g}")
    ax.legend(fontsize="small")
    return fig


def plot_nyquist(analysis: Analysis) -> Any:
    """Nyquist curves of every identified model and the true plant, with the measured points.

    The measured point ``-1/N`` of the describing function (:func:`measured_point`)
    and the harmonics ``G(j k w)`` estimated from the recorded cycle are marked.
    """
    w = nyquist_frequencies(analysis)
    fig = _figure(size=(7.0, 6.0))
    ax = fig.subplots()
    for label, res in _models(analysis).items():
        g = res.model.frequency_response(w)
        ax.plot(g.real, g.imag, lw=1.2, label=f"{label}: {model_label(res)}")
    if analysis.true_plant is not None:
        g = analysis.true_plant.frequency_response(w)
        ax.plot(g.real, g.imag, "--", color="k", lw=1.5, label=TRUE_LABEL)
    pts = _measured_harmonics(analysis)
    if pts:
        ax.plot([h.G.real for h in pts], [h.G.imag for h in pts], "s", color="C7", mfc="none",
                label="measured G(jkw), k = " + ",".join(str(h.k) for h in pts))
    p = measured_point(analysis)
    ax.plot([p.real], [p.imag], "x", color="r", ms=10, mew=2, label="measured -1/N(a)")
    ax.axhline(0.0, color="0.8", lw=0.5)
    ax.axvline(0.0, color="0.8", lw=0.5)
    ax.set_xlabel("Re G(jw)")
    ax.set_ylabel("Im G(jw)")
    ax.set_title("Nyquist plot of the identified models")
    ax.legend(fontsize="x-small")
    return fig


def plot_bode(analysis: Analysis) -> Any:
    """Bode magnitude and phase (dead time exact) of the models and the true plant."""
    w = bode_frequencies(analysis)
    fig = _figure(size=(8.0, 6.0))
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    curves: dict[str, Plant] = {f"{k}: {model_label(r)}": r.model for k, r in _models(analysis).items()}
    if analysis.true_plant is not None:
        curves[TRUE_LABEL] = analysis.true_plant
    for label, plant in curves.items():
        g = plant.frequency_response(w)
        style = {"ls": "--", "color": "k"} if label == TRUE_LABEL else {}
        ax_m.loglog(w, np.abs(g), label=label, **style)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(g))), **style)
    pts = _measured_harmonics(analysis)
    if pts:
        ax_m.loglog([h.omega for h in pts], [abs(h.G) for h in pts], "s", color="C7", mfc="none",
                    label="measured G(jkw)")
        phases = [math.degrees(math.atan2(h.G.imag, h.G.real)) for h in pts]
        # put each measured phase on the branch of the first curve's unwrapped phase
        ref = next(iter(curves.values()), None)
        if ref is not None:
            ref_phase = np.degrees(np.unwrap(np.angle(ref.frequency_response(w))))
            for i, h in enumerate(pts):
                target = float(np.interp(h.omega, w, ref_phase))
                phases[i] += 360.0 * round((target - phases[i]) / 360.0)
        ax_p.semilogx([h.omega for h in pts], phases, "s", color="C7", mfc="none")
    ax_m.set_ylabel("|G(jw)|")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("w [rad/s]")
    ax_m.legend(fontsize="x-small")
    ax_m.set_title("Bode plot")
    return fig


def plot_steps(analysis: Analysis) -> Any:
    """Unit step responses of the true plant (if known) and every identified model."""
    curves: dict[str, Plant] = {f"{k}: {model_label(r)}": r.model for k, r in _models(analysis).items()}
    if analysis.true_plant is not None:
        curves[TRUE_LABEL] = analysis.true_plant
    horizon = 0.0
    for plant in curves.values():
        slow = max([*plant._time_constants(), 1e-3])
        horizon = max(horizon, plant.dead_time + 8.0 * slow if plant.stable
                      else 10.0 * max(plant.dead_time, slow))
    fig = _figure()
    ax = fig.subplots()
    for label, plant in curves.items():
        t, y = step_response(plant, horizon, n=1500)
        style = {"ls": "--", "color": "k"} if label == TRUE_LABEL else {}
        ax.plot(t, y, label=label, **style)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("y (unit step at t = 0)")
    ax.set_title("Step responses of the plant and the models")
    ax.legend(fontsize="x-small")
    return fig


def closed_loop_candidates(analysis: Analysis, rules: Sequence[str] | None = None) -> dict[str, Any]:
    """rule -> ClosedLoopMetrics shown in :func:`plot_closed_loop` (on the true plant when known)."""
    names = tuple(rules) if rules is not None else CANDIDATE_RULES
    out: dict[str, Any] = {}
    for rule in names:
        tu = analysis.tunings.get(rule)
        if isinstance(tu, str) or tu is None:
            continue
        if analysis.true_plant is not None:
            ev = analysis.true.get(rule)
            metrics = None if ev is None or isinstance(ev, str) else ev.metrics
        else:
            metrics = tu.metrics
        if metrics is not None and metrics.stable and metrics.setpoint is not None:
            out[rule] = metrics
    return out


def plot_closed_loop(analysis: Analysis, rules: Sequence[str] | None = None) -> Any:
    """Setpoint-step and load-step responses of the candidate tunings.

    On the true plant when it is known, otherwise predicted on the identified model.
    """
    cands = closed_loop_candidates(analysis, rules)
    fig = _figure(size=(10.0, 6.0))
    axes = fig.subplots(2, 2, sharex="col")
    where = TRUE_LABEL if analysis.true_plant is not None else f"model ({analysis.model.spec})"
    for rule, m in cands.items():
        tu = analysis.tunings[rule]
        label = f"{rule} ({tu.rule})" if rule == "auto" else rule
        for col, resp in enumerate((m.setpoint, m.load)):
            axes[0, col].plot(resp.t, resp.y, lw=1.0, label=label)
            axes[1, col].plot(resp.t, resp.u, lw=1.0, label=label)
    if cands:
        # show the transients, not the long settled tails
        ends = [max(m.settling_time, m.settling_time_load) for m in cands.values()]
        finite = [e for e in ends if math.isfinite(e) and e > 0]
        if finite:
            for ax in axes[1]:
                ax.set_xlim(0.0, 1.5 * max(finite))
        first = next(iter(cands.values()))
        axes[0, 0].plot(first.setpoint.t, first.setpoint.r, color="0.5", lw=0.8, ls=":", label="setpoint")
    axes[0, 0].set_title(f"setpoint step on the {where}")
    axes[0, 1].set_title(f"load step at the plant input, {where}")
    axes[0, 0].set_ylabel("y")
    axes[1, 0].set_ylabel("u")
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize="x-small")
    return fig


#: figure name -> function(analysis) -> Figure, in report order
FIGURES: dict[str, Any] = {
    "data": plot_data,
    "limit_cycle": plot_limit_cycle,
    "waveforms": plot_waveforms,
    "nyquist": plot_nyquist,
    "bode": plot_bode,
    "step": plot_steps,
    "closed_loop": plot_closed_loop,
}
