"""One entry point for identification: data in, :class:`Identification` out.

``identify`` is a pipeline: measure the experiment once
(:func:`~relaytune.identification.measure_experiment`, or take one measured
before), resolve how the relay switched and the static gain, pick the method
(``auto``: :mod:`.auto`) from the registry (:mod:`.methods`), run it on the
direct-acting view of the loop, restore the process's sign, and check the
result against a second method. ``identify_from_values`` runs the same pipeline
on the reference's hardware numbers ``(A_p, T, h)`` alone.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from relaytune._validation import as_float
from relaytune.exceptions import IdentificationError, InvalidParameterError
from relaytune.identification.auto import choose_method
from relaytune.identification.experiment import MeasuredExperiment, measure_experiment
from relaytune.identification.gain import biased_relay_gain
from relaytune.identification.methods import get_method, method_names
from relaytune.identification.problem import Estimate, Problem
from relaytune.identification.result import Identification
from relaytune.identification.structures import DOMAINS, STRUCTURES, Structure, get_structure
from relaytune.identification.switching import resolve_switching
from relaytune.identification.ultimate import ultimate_point
from relaytune.relay import PID
from relaytune.signals import LimitCycle, Recording

__all__ = ["METHODS", "STRUCTURES", "identify", "identify_from_values"]

#: every method name, 'auto' first (the registry's, plug-ins included)
METHODS = method_names()
#: relative disagreement between two methods worth a warning when it exceeds their uncertainty
_AGREE = 0.02


def _gain_option(gain: Any) -> float | None:
    if gain is None:
        return None
    g = as_float("gain", gain)
    if g == 0.0:
        raise InvalidParameterError("`gain` must be non-zero (negative for a reverse-acting process); got 0.")
    return g


def _pid_option(pid: Any) -> PID | None:
    if pid is not None and not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(pid).__name__}.")
    return pid


def identify(
    data: Recording | LimitCycle | MeasuredExperiment,
    *,
    model: str = "fopdt",
    method: str = "auto",
    gain: float | None = None,
    relay_height: float | None = None,
    hysteresis: float | None = None,
    pid: PID | None = None,
    operating_point: tuple[float, float] | None = None,
    distinct_poles: bool = False,
    switching: str | None = None,
    settle_tolerance: float = 0.02,
    min_cycles: int = 3,
    method_options: dict[str, Any] | None = None,
) -> Identification:
    """Identify a process model from a relay experiment.

    Parameters
    ----------
    data : Recording, LimitCycle or MeasuredExperiment
        A recorded experiment (``t``, ``y`` and preferably ``u``), a limit cycle
        measured with :func:`relaytune.signals.measure_limit_cycle`, or an experiment
        measured once with :func:`measure_experiment` (to identify several models
        without measuring again).
    model : str
        Structure: 'fopdt', 'sopdt', 'ipdt', 'ifopdt' or 'ufopdt'.
    method : str
        'df', 'df-thesis', 'exact', 'harmonic', 'fit', a plug-in such as 'ml', or
        'auto' (default: the most accurate method the data allow; the result says
        which and why).
    gain : float, optional
        Known static gain K (negative for a reverse-acting process). Otherwise K
        comes from a biased relay (``(y_mean - y0)/(u_mean - u0)`` over whole
        periods) or from the method.
    relay_height, hysteresis : float, optional
        Override the values measured from ``u`` / the switching levels.
    pid : PID, optional
        The PID in parallel with the relay (online scheme).
    operating_point : (float, float), optional
        ``(u0, y0)`` at rest; default from the recording's metadata, else its rest
        before the test.
    distinct_poles : bool
        SOPDT with two lags (``T2``).
    switching : {'analog', 'sample'}, optional
        How the relay switched; default the metadata's, else decided from the data.
    settle_tolerance : float
        Passed to the limit-cycle measurement (loosened up to 5x, with a warning).
    min_cycles : int
        Settled cycles required (default 3; 1 for a short clean record, with a warning).
    method_options : dict, optional
        Options of the chosen method (``{"model_dir": path}`` for 'ml').

    Returns
    -------
    Identification

    Raises
    ------
    InvalidParameterError
        Unknown model/method or a bad option.
    LimitCycleNotFoundError
        No settled relay oscillation in the data.
    IdentificationError
        The method cannot produce a model from these data.

    Examples
    --------
    >>> from relaytune.identification import identify
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0), Relay(),
    ...                                 dt=0.005, duration=120.0)
    >>> res = identify(exp.to_recording(), model="fopdt", gain=1.0)
    >>> res.method, round(res.parameters["T1"], 3), round(res.parameters["D"], 3)
    ('harmonic', 5.0, 1.0)
    """
    structure = get_structure(model)
    if method != "auto":
        get_method(method)  # a clear error for an unknown or unavailable method, before measuring
    gain = _gain_option(gain)
    pid = _pid_option(pid)
    structure.names(distinct_poles=bool(distinct_poles))
    if isinstance(data, MeasuredExperiment):
        if any(v is not None for v in (relay_height, hysteresis, operating_point, switching)):
            raise InvalidParameterError(
                "`data` is an experiment measured before: give relay_height, hysteresis, "
                "operating_point and switching to measure_experiment instead."
            )
        m = data
    else:
        m = measure_experiment(data, relay_height=relay_height, hysteresis=hysteresis,
                               operating_point=operating_point, switching=switching,
                               settle_tolerance=settle_tolerance, min_cycles=min_cycles)
    return identify_measured(m, structure, method, gain=gain, pid=pid,
                             distinct_poles=bool(distinct_poles), method_options=method_options)


def identify_measured(m: MeasuredExperiment, structure: Structure, method: str, *,
                      gain: float | None = None, pid: PID | None = None,
                      distinct_poles: bool = False, cross_check: bool = True,
                      method_options: dict[str, Any] | None = None) -> Identification:
    """The pipeline after the measurement (see :func:`identify`)."""
    notes = list(m.notes)
    sign = m.sign
    if gain is not None and (gain > 0) != (sign > 0) and not m.from_values and m.cycle.switches is not None:
        notes.append(
            f"the given gain {gain:.4g} has the opposite sign to the relay's action in the data "
            f"({'reverse' if sign < 0 else 'direct'}-acting loop): the data's sign is used. If the "
            "process is direct-acting, a channel is inverted (check the wiring and the probes' polarity; `import-scope` has --y-scale/--u-scale).")
    elif gain is not None and m.from_values:
        sign = 1 if gain > 0 else -1
    if sign < 0 and gain is None and not m.from_values:
        notes.append("the relay acts in reverse (u rises with y): a reverse-acting process, K < 0. If "
                     "the process is direct-acting, a channel is inverted (check the wiring and the probes' polarity; `import-scope` has --y-scale/--u-scale).")
    k_abs = abs(gain) if gain is not None else None
    sw, sw_notes = resolve_switching(m, structure, pid=pid)
    notes.extend(sw_notes)
    p = m.problem(structure, gain=k_abs, gain_source="given" if k_abs is not None else None,
                  pid=pid, distinct_poles=distinct_poles, switching=sw)
    p = replace(p, method_options=dict(method_options or {}))
    if k_abs is None:
        kb, per, sk, note = biased_relay_gain(p)
        if note:
            notes.append(note)
        if kb is not None:
            p = replace(p, gain=kb, gain_source="biased-relay", gain_cycles=per, gain_error=sk)
    if method == "auto":
        chosen, reason = choose_method(p)
    else:
        chosen, reason = method, get_method(method).summary
    est = _run(chosen, p)
    if cross_check and method == "auto":
        est, agree_notes = _cross_check(chosen, p, est)
        notes.extend(agree_notes)
    return _result(m, p, chosen, reason, est, notes, sign)


def _run(name: str, p: Problem) -> Estimate:
    meth = get_method(name)
    if meth.structures is not None and p.structure.name not in meth.structures:
        raise InvalidParameterError(
            f"`method` {name!r} does not identify `model` {p.structure.name!r} (it covers "
            f"{', '.join(x.upper() for x in meth.structures)}); use another --method or --model."
        )
    if meth.needs_waveform and not p.has_waveform:
        raise IdentificationError(
            f"the {name} method needs the recorded plant input `u` and the cycles; the data have "
            "none (identify from the record, or use method 'exact')."
        )
    return meth.run(p)


def _cross_check(chosen: str, p: Problem, est: Estimate) -> tuple[Estimate, list[str]]:
    """Run the other waveform method; disagreement beyond both uncertainties is said and covered."""
    other = {"harmonic": "fit", "fit": "harmonic"}.get(chosen)
    if other is None or not p.has_waveform:
        return est, []
    meth = get_method(other)
    if meth.structures is not None and p.structure.name not in meth.structures:
        return est, []
    if other == "fit" and not p.at_rest and p.gain is None:
        return est, []  # a mid-oscillation fit with K unknown adds no independent information
    try:
        alt = meth.run(p)
    except IdentificationError:
        return est, []
    notes, unc = [], dict(est.uncertainty)
    worst = 0.0
    for name, v in est.parameters.items():
        a = alt.parameters.get(name)
        if a is None or not (math.isfinite(v) and math.isfinite(a)) or v == 0:
            continue
        diff = abs(a - v)
        s1 = est.uncertainty.get(name, math.nan)
        s2 = alt.uncertainty.get(name, math.nan)
        sig = math.hypot(s1 if math.isfinite(s1) else 0.0, s2 if math.isfinite(s2) else 0.0)
        if diff > max(2.0 * sig, _AGREE * abs(v)):
            worst = max(worst, diff / abs(v))
            unc[name] = math.hypot(s1 if math.isfinite(s1) else 0.0, diff)
    if worst > 0:
        notes.append(f"methods disagree: '{other}' differs from '{chosen}' by up to {100 * worst:.3g} % "
                     f"(beyond their uncertainties); the uncertainty now covers the difference. Check "
                     "the structure (--model), the switching (--switching) and the operating point.")
        est = Estimate(est.parameters, unc, est.residual, est.gain_source, est.notes, est.detail,
                       {**est.extra, "cross_check": {other: alt.parameters}})
    return est, notes


def _check_plausible(structure: Structure, params: dict[str, float], period: float) -> None:
    """Refuse numbers no relay experiment can support (noise or a wrong structure fitted)."""
    for name, val in params.items():
        domain = DOMAINS.get(name, "positive")
        if name == "K":
            bad = not math.isfinite(val) or val == 0
        elif name == "zeta":  # dimensionless: a damping beyond 1e4 is a pole at the origin
            bad = not (math.isfinite(val) and 0 < val < 1e4)
        else:  # a time: beyond 1e4 periods the test cannot have seen it
            bad = not math.isfinite(val) or (domain != "real" and val < 0) or abs(val) > 1e4 * period
        if bad:
            hint = ""
            if name in ("T1", "T2") and structure.name in ("fopdt", "sopdt") and val > 1e4 * period:
                hint = (" A lag this long means the process integrates over the test (--model ipdt or "
                        "ifopdt), or the structure is wrong (a lightly damped process: --model usopdt); "
                        "`relaytune tune RUN.CSV` compares the structures and says which fits.")
            raise IdentificationError(
                f"the identified {name} = {val:.6g} is implausible for an oscillation of period "
                f"{period:.6g} s; the data do not look like a relay limit cycle of a {structure.name} "
                f"model.{hint}"
            )


def _result(m: MeasuredExperiment, p: Problem, method: str, reason: str, est: Estimate,
            notes: list[str], sign: int) -> Identification:
    params = dict(est.parameters)
    _check_plausible(p.structure, params, float(p.cycle.period))
    unc = dict(est.uncertainty)
    source = est.gain_source or p.gain_source or "fit"
    if source == "given":
        unc["K"] = 0.0
    elif source == "assumed":
        unc["K"] = math.nan  # an assumed value has no measured spread: it must not look exact
    if sign < 0:
        params["K"] = -params["K"]
    notes.extend(est.notes)
    if est.residual > 0.05:
        notes.append(f"the model reproduces the data poorly (relative residual {est.residual:.3g}); "
                     "consider another structure.")
    model = p.structure.build(params)
    lc = m.cycle
    ultimate = ultimate_point(model, p.relay_height, float(lc.amplitude), float(lc.period))
    return Identification(
        model=model, structure=p.structure.name, method=method, parameters=params, uncertainty=unc,
        gain_source=source, residual=float(est.residual), reason=reason + est.detail,
        warnings=tuple(dict.fromkeys(notes)), limit_cycle=lc, ultimate=ultimate,
        relay={"amplitude": p.relay_height, "hysteresis": p.hysteresis, "bias": p.bias},
        switching=p.switching, from_values=m.from_values,
    )


def identify_from_values(
    amplitude: float,
    period: float,
    relay_height: float,
    *,
    gain: float | None = 1.0,
    model: str = "fopdt",
    method: str = "df",
    hysteresis: float = 0.0,
    pid: PID | None = None,
) -> Identification:
    """Identify a model from the limit cycle's amplitude and period alone (the reference's way).

    Parameters
    ----------
    amplitude : float
        Peak amplitude ``A_p`` of the output oscillation.
    period : float
        Full period ``T`` in seconds.
    relay_height : float
        Relay height ``h``.
    gain : float or None
        Static gain ``K`` (the reference measures it in a steady-state test;
        negative for a reverse-acting process); None assumes 1 and says so.
        Ignored for IPDT (identified).
    model : str
        One of :data:`STRUCTURES`.
    method : {'df', 'df-thesis', 'exact', 'auto'}
        ``auto`` picks ``exact``.
    hysteresis : float
        Relay hysteresis (output units).
    pid : PID, optional
        The PID in parallel with the relay (online scheme).

    Returns
    -------
    Identification

    Examples
    --------
    >>> from relaytune.identification import identify_from_values
    >>> r = identify_from_values(0.0655, 2.5988, 6.0, model="fopdt", method="df")
    >>> round(r.parameters["T1"], 3), round(r.parameters["D"], 4)
    (48.239, 0.6532)
    """
    structure = get_structure(model)
    if method not in ("df", "df-thesis", "exact", "auto"):
        raise InvalidParameterError(
            f"`method` must be one of df, df-thesis, exact, auto from values alone (the others need "
            f"a recorded waveform); got {method!r}."
        )
    m = MeasuredExperiment.from_cycle_values(amplitude, period, relay_height, hysteresis=hysteresis)
    gain = _gain_option(gain)
    if structure.integrating and structure.name == "ipdt":
        gain = None
    return identify_measured(m, structure, method, gain=gain, pid=_pid_option(pid))
