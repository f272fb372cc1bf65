"""The ``fit`` method: least squares of the model's exact response against the whole record.

The model is driven by the recorded plant input, reconstructed from the relay's
switches exactly as it happened (:mod:`.inputs`), and its output at the sample
times is exact (:mod:`.response`), so the fit holds at any sampling and for
either kind of relay. A record that starts at rest identifies the static gain
from the start-up transient even with a symmetric relay; the rest input, when
unknown, is solved for with it. A record that starts mid-oscillation is fitted
with the free response of an unknown initial state (:mod:`.waveform`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import IdentificationError
from relaytune.identification.inputs import input_steps
from relaytune.identification.problem import Estimate, Problem
from relaytune.identification.response import TIME_DOMAIN_STRUCTURES, InputSteps, step_response_sum
from relaytune.identification.structures import get_structure
from relaytune.identification.waveform import MAX_EVAL_SAMPLES, WaveformFit, fit_response

__all__ = ["run_fit", "simulate_model"]


def simulate_model(structure: str, params: dict[str, float], t: ArrayLike, v: ArrayLike
                   ) -> NDArray[np.float64]:
    """Response from rest of a model to the input `v` held between the uniform times `t`.

    Parameters
    ----------
    structure : str
        'fopdt', 'sopdt', 'ipdt' or 'ifopdt'.
    params : dict
        K, T1, D (and T2).
    t : array_like
        Uniform sample times (s).
    v : array_like
        Input deviation; ``v[k]`` holds on ``[t[k], t[k+1])`` (``len(t) - 1`` or ``len(t)`` values).

    Returns
    -------
    ndarray
        Output deviation at every sample time.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.fit import simulate_model
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> y = simulate_model("fopdt", {"K": 2.0, "T1": 1.0, "D": 1.0}, t, np.ones(500))
    >>> abs(float(y[-1]) - 2 * (1 - float(np.exp(-4.0)))) < 1e-12
    True
    """
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)[: t.size - 1]
    steps = np.diff(np.concatenate([[0.0], v]))
    return step_response_sum(structure, params, InputSteps(t[: v.size], steps), t)


def run_fit(p: Problem) -> Estimate:
    """The ``fit`` method on a measured experiment.

    Raises
    ------
    IdentificationError
        Without a recorded ``u``, for a structure without a time-domain response
        (the unstable FOPDT: use the harmonic method), or if the fit fails.
    """
    rec, lc, s = p.recording, p.cycle, p.structure
    if not p.has_waveform or rec is None:
        raise IdentificationError("the waveform fit needs a recording with the plant input `u`.")
    if s.name not in TIME_DOMAIN_STRUCTURES:
        raise IdentificationError(
            f"the waveform fit does not cover model {s.name!r} (its unstable mode cannot be "
            "simulated over a long record); use method 'harmonic'."
        )
    t = rec.t
    notes: list[str] = []
    start = dict(lc_start(p))
    free_steps: tuple[float, ...] = ()
    y0: float | None
    if p.at_rest:
        # from rest: the transient is data too (K even from a symmetric relay)
        t_from = float(t[0])
        if p.operating_point is not None:
            u0, y0 = p.operating_point
        else:
            u0, y0 = float(lc.relay_bias), float(np.median(rec.y[: max(2, min(10, rec.n // 100))]))
            free_steps = (float(t[0]),)  # the rest input is unknown: solve for it
            notes.append("operating point not given: the record is taken to start at rest at its first "
                         "samples, and the rest input is solved for (give `operating_point`, "
                         "--operating-point U0,Y0, if it is known).")
        free_state = False
    else:
        # mid-oscillation: an unknown initial state, fitted after one period
        t_from = max(float(lc.cycle_starts[0]), float(t[0]) + float(lc.period))
        u0 = p.operating_point[0] if p.operating_point is not None else float(lc.relay_bias)
        y0 = p.operating_point[1] if p.operating_point is not None else None
        free_state = True
    i0 = int(np.searchsorted(t, t_from))
    stride = max(1, (t.size - i0) // MAX_EVAL_SAMPLES + 1)
    idx = np.arange(i0, t.size, stride)
    if idx.size < 10:
        raise IdentificationError(f"the waveform fit needs at least 10 samples; got {idx.size}.")
    per_period = max(int(round(lc.period / (rec.dt * stride))), 1)
    fixed = p.gain if not s.integrating else None
    steps = input_steps(p, u0)

    def run(gain: float | None, begin: dict[str, float], others: tuple[dict[str, float], ...] = ()
            ) -> WaveformFit:
        return fit_response(s.name, t[idx], rec.y[idx], steps, begin, gain=gain, y0=y0,
                            free_state=free_state, distinct_poles=p.distinct_poles,
                            correlation_lags=per_period, free_step_times=free_steps,
                            other_starts=others)

    fit = run(fixed, start, _grid_starts(p))
    unc = dict(fit.uncertainty)
    if fixed is not None and p.gain_source == "biased-relay" and p.gain_cycles is not None \
            and p.gain_cycles.size >= 2:
        # the biased-relay gain's standard error, carried into the other parameters
        sk = p.gain_error
        if sk > 0 and np.isfinite(sk):
            moved = run(fixed + sk, fit.parameters).parameters
            for name, value in fit.parameters.items():
                if name != "K":
                    unc[name] = float(np.hypot(unc[name], moved[name] - value))
            unc["K"] = sk
    elif fixed is not None and p.gain_source == "biased-relay":
        unc["K"] = float("nan")  # one cycle's mean has no spread to tell its error by
    if p.at_rest:
        _structure_check(p, s.name, t, rec.y, steps, fit.parameters, fixed, per_period, unc, notes)
    source = None if fixed is not None else "fit"
    return Estimate(fit.parameters, unc, residual=fit.residual, gain_source=source,
                    notes=tuple(notes))


def _structure_check(p: Problem, structure: str, t: NDArray[np.float64], y: NDArray[np.float64],
                     steps: InputSteps, params: dict[str, float], fixed: float | None,
                     per_period: int, unc: dict[str, float], notes: list[str]) -> None:
    """Fit the settled cycles alone; a structure that fits both ways gives the same parameters.

    The start-up transient weighs the low frequencies, the cycles the oscillation's: a structure
    that describes the process gives the same parameters from either (within their noise); one
    that does not gives different ones, and no covariance shows that. The difference, when it
    is significant, is added to the uncertainty, and said.
    """
    lc = p.cycle
    t_from = max(float(lc.cycle_starts[0]), float(t[0]) + float(lc.period))
    i0 = int(np.searchsorted(t, t_from))
    stride = max(1, (t.size - i0) // MAX_EVAL_SAMPLES + 1)
    idx = np.arange(i0, t.size, stride)
    if idx.size < 10 or lc.cycles_used < 3:
        return
    try:
        alt = fit_response(structure, t[idx], y[idx], steps, params, gain=fixed, y0=None,
                           free_state=True, distinct_poles=p.distinct_poles,
                           correlation_lags=per_period, max_evaluations=120)
    except IdentificationError:
        return
    worst = 0.0
    for name, value in params.items():
        other = alt.parameters.get(name)
        if other is None or not (np.isfinite(other) and value != 0):
            continue
        diff = abs(other - value)
        both = float(np.hypot(unc.get(name, 0.0) if np.isfinite(unc.get(name, np.nan)) else 0.0,
                              alt.uncertainty.get(name, 0.0)
                              if np.isfinite(alt.uncertainty.get(name, np.nan)) else 0.0))
        if diff > 2.0 * both and diff > 1e-3 * abs(value):
            unc[name] = float(np.hypot(unc.get(name, 0.0) if np.isfinite(unc.get(name, np.nan)) else 0.0,
                                       diff))
            worst = max(worst, diff / abs(value))
    if worst > 0.0:
        notes.append(f"the {structure} model fitted to the start-up and to the settled cycles differs by up "
                     f"to {100 * worst:.3g} %: the structure does not describe the process over both, so "
                     "the uncertainty includes that difference; another structure (--model) may fit.")


def _grid_starts(p: Problem) -> tuple[dict[str, float], ...]:
    """A few lag/dead-time pairs spanning what a relay cycle of this period can come from."""
    period = float(p.cycle.period)
    d0 = float(p.cycle.time_to_peak) if np.isfinite(p.cycle.time_to_peak) else 0.25 * period
    d0 = min(max(d0, 0.02 * period), 0.45 * period)
    out = []
    for ratio in (0.1, 0.4, 1.5, 6.0):
        q = {"T1": ratio * period, "D": d0}
        if p.distinct_poles:
            q["T2"] = 0.2 * ratio * period
        out.extend(p.structure.starts(q))
    return tuple(out)


def lc_start(p: Problem) -> dict[str, float]:
    """Starting parameters: the harmonic fit when it works, else the describing-function forms."""
    from relaytune.identification.harmonic import harmonic_start

    try:
        return harmonic_start(p)
    except IdentificationError:
        pass
    s, lc = p.structure, p.cycle
    k = p.gain or 1.0
    form = s.df if s.df is not None else get_structure("sopdt").df
    assert form is not None
    q = form(p.relay_height, lc.amplitude, lc.period, k, min(p.hysteresis, 0.9 * lc.amplitude))
    q = s.starts(q)[0]
    if p.distinct_poles:
        q = {**q, "T2": 0.5 * q["T1"], "T1": 1.5 * q["T1"]}
    return q
