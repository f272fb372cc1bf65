"""Every structure identified independently, and the one to use, with the reason.

:func:`compare_models` measures the experiment once, identifies each structure
(a failure becomes a reason, never an exception), adds an integrating model when
the lag found is far longer than the test can see, and scores every model by one
yardstick: how well its exact response reproduces the recorded cycles
(:func:`waveform_misfit`). The simplest structure that fits about as well as the
best wins; a model that does not reproduce the data is never recommended
silently (``reproduces_data``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from relaytune.exceptions import InvalidParameterError, RelayTuneError
from relaytune.identification.api import identify_measured
from relaytune.identification.experiment import MeasuredExperiment, measure_experiment
from relaytune.identification.inputs import input_steps
from relaytune.identification.response import (
    TIME_DOMAIN_STRUCTURES,
    free_response_basis,
    step_response_sum,
)
from relaytune.identification.result import Identification
from relaytune.identification.structures import get_structure
from relaytune.identification.waveform import MAX_EVAL_SAMPLES

__all__ = ["DEFAULT_STRUCTURES", "RICHER_STRUCTURES", "ModelComparison", "compare_models", "waveform_misfit"]

#: the structures compared by default (an integrating one is added when the data call for it)
DEFAULT_STRUCTURES = ("fopdt", "sopdt")
#: tried as well when none of the compared structures reproduces the cycles to _RICHER_ABOVE
RICHER_STRUCTURES = ("usopdt", "sopdtz")
#: a misfit this small needs no richer structure (a lightly damped or non-minimum-phase process
#: can leave a few per cent with a SOPDT whose gain is far off)
_RICHER_ABOVE = 0.01
#: a model whose misfit exceeds this (relative RMS over the cycles, noise removed) does not
#: reproduce the data
MAX_MISFIT = 0.1
#: a lag this many periods long cannot be told from an integrator by a relay test
_INTEGRATING_LAG = 20.0
_COMPLEXITY = {"ipdt": 0, "fopdt": 1, "ifopdt": 2, "sopdt": 2, "ufopdt": 3, "usopdt": 3, "sopdtz": 3}


def waveform_misfit(m: MeasuredExperiment, ident: Identification) -> float:
    """Relative RMS misfit of a model's exact response to the settled cycles (NaN if undefined).

    The model's parameters are fixed; only its initial state and the output level
    are fitted (linearly), so every structure and method is judged alike.
    """
    s = get_structure(ident.structure)
    rec, lc = m.recording, m.cycle
    if rec is None or rec.u is None or s.name not in TIME_DOMAIN_STRUCTURES or lc.cycle_starts.size < 2:
        return math.nan
    p = m.problem(s, switching=ident.switching)
    params = dict(ident.parameters)
    if m.sign < 0:
        params["K"] = -params["K"]
    t0 = max(float(lc.cycle_starts[0]), float(rec.t[0]) + float(lc.period))
    i0 = int(np.searchsorted(rec.t, t0))
    stride = max(1, (rec.n - i0) // MAX_EVAL_SAMPLES + 1)
    direct = p.recording  # the recording as the problem sees it (y negated if reverse-acting)
    assert direct is not None
    t, y = rec.t[i0::stride], direct.y[i0::stride]
    if t.size < 8:
        return math.nan
    u0 = p.operating_point[0] if p.operating_point is not None else float(lc.relay_bias)
    forced = step_response_sum(s.name, params, input_steps(p, u0), t)
    basis = free_response_basis(s.name, {**params, "K": 1.0}, t)
    resid = y - forced
    coef, *_ = np.linalg.lstsq(basis, resid, rcond=None)
    r = resid - basis @ coef
    scale = float(np.std(y))
    noise = float(lc.noise_std) if math.isfinite(lc.noise_std) else 0.0
    excess = max(float(np.mean(r * r)) - noise * noise, 0.0)
    return math.sqrt(excess) / scale if scale > 0 else math.nan


@dataclass(frozen=True)
class ModelComparison:
    """Every structure's identification and the one to use.

    Attributes
    ----------
    experiment : MeasuredExperiment
        The experiment, measured once.
    results : dict
        structure -> :class:`Identification`, or the reason it failed (str).
    misfits : dict
        structure -> :func:`waveform_misfit` of its model (NaN where undefined).
    best : Identification or None
        The model to use (None if no structure produced one).
    reason : str
        Why that one.
    warnings : tuple of str
        What the comparison found (disagreements, a poor fit, an integrating process).
    plausible : tuple of str
        The best structure first, then every other one whose model reproduces the cycles
        about as well or better (misfit at most 20 % + 0.5 % above the best's, and at most
        :data:`MAX_MISFIT`; richer structures passed over for the choice included): models
        the data cannot tell apart, on which a controller should be checked.
    """

    experiment: MeasuredExperiment
    results: dict[str, Identification | str]
    misfits: dict[str, float]
    best: Identification | None
    reason: str
    warnings: tuple[str, ...]
    plausible: tuple[str, ...] = ()

    @property
    def reproduces_data(self) -> bool:
        """The best model's exact response reproduces the recorded cycles (misfit <= MAX_MISFIT)."""
        if self.best is None:
            return False
        mis = self.misfits.get(self.best.structure, math.nan)
        return not math.isfinite(mis) or mis <= MAX_MISFIT

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the chosen model in full, the others' parameters or errors)."""
        return {
            "best": None if self.best is None else self.best.structure,
            "reason": self.reason,
            "reproduces_data": self.reproduces_data,
            "plausible": list(self.plausible),
            "misfits": dict(self.misfits),
            "results": {k: (v.to_dict() if isinstance(v, Identification) else {"error": v})
                        for k, v in self.results.items()},
            "warnings": list(self.warnings),
        }


def compare_models(
    data: Any,
    *,
    structures: Sequence[str] = DEFAULT_STRUCTURES,
    method: str = "auto",
    gain: float | None = None,
    pid: Any = None,
    distinct_poles: bool = False,
    integrating: bool = True,
    richer: bool = True,
    method_options: dict[str, Any] | None = None,
    **measure_options: Any,
) -> ModelComparison:
    """Identify each structure independently and choose the one to use.

    Parameters
    ----------
    data : Recording, LimitCycle or MeasuredExperiment
        As for :func:`~relaytune.identification.identify`.
    structures : sequence of str
        Structures to compare (default FOPDT and SOPDT).
    method : str
        Identification method for every structure (default 'auto').
    gain, pid, distinct_poles : optional
        As for :func:`~relaytune.identification.identify` (``distinct_poles`` for SOPDT).
    integrating : bool
        Add IPDT when a lag is far longer than the test can resolve (default True).
    richer : bool
        Add :data:`RICHER_STRUCTURES` (underdamped SOPDT, SOPDT with a zero) when no
        compared structure reproduces the cycles within 1 % (default True).
    method_options : dict, optional
        Options of the method (``{"model_dir": ...}`` for 'ml').
    **measure_options
        Passed to :func:`measure_experiment` (relay_height, hysteresis,
        operating_point, switching, settle_tolerance, min_cycles).

    Returns
    -------
    ModelComparison

    Examples
    --------
    >>> from relaytune.plants import SOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(SOPDT(1.0, 2.0, 0.5), Relay(), dt=0.01, duration=60.0)
    >>> cmp = compare_models(exp.to_recording(), gain=1.0)
    >>> cmp.best.structure, cmp.reproduces_data
    ('sopdt', True)
    """
    if isinstance(structures, str):
        structures = (structures,)
    names = [get_structure(s).name for s in structures]
    if not names:
        raise InvalidParameterError("`structures` must name at least one model structure; got none.")
    m = measure_experiment(data, **measure_options)
    results: dict[str, Identification | str] = {}
    for name in dict.fromkeys(names):
        results[name] = _one(m, name, method, gain, pid, distinct_poles and _has_t2(name), method_options)
    notes: list[str] = []
    if integrating and "ipdt" not in results and _looks_integrating(m, results):
        results["ipdt"] = _one(m, "ipdt", method, gain, pid, False, method_options)
        notes.append("the lag identified is far longer than the test can resolve (or unidentifiable): the "
                     "process behaves as an integrator over the test, so IPDT was identified too.")
    misfits = {k: (waveform_misfit(m, v) if isinstance(v, Identification) else math.nan)
               for k, v in results.items()}
    finite = [v for v in misfits.values() if math.isfinite(v)]
    extra = [n for n in RICHER_STRUCTURES if n not in results]
    passed_over = set()
    if richer and extra and finite and min(finite) > _RICHER_ABOVE:
        for name in extra:
            results[name] = _one(m, name, method, gain, pid, distinct_poles and _has_t2(name), method_options)
            v = results[name]
            misfits[name] = waveform_misfit(m, v) if isinstance(v, Identification) else math.nan
            if isinstance(v, Identification) and v.parameters.get("zeta", 0.0) >= 1.0 and not distinct_poles:
                # an overdamped quadratic is a SOPDT with two lags: identify it as that, which every
                # tuning rule for SOPDT takes
                if _distinct_sopdt(m, method, gain, pid, method_options, results, misfits):
                    notes.append("the quadratic found is overdamped (zeta >= 1): the process is a SOPDT "
                                 "with two different lags, identified as such (--distinct-poles).")
                passed_over.add(name)
                continue
            # a richer structure earns its place by explaining the cycles, not by fitting a little
            # better: with the gain barely seen by a symmetric relay, a near miss is often far off.
            # When no compared structure reproduces the data at all, one that does beats a refusal
            # (a non-minimum-phase process: the SOPDT with a zero); the caller checks its advice
            # against the other models that fit as well (`plausible`).
            if not (misfits[name] <= _RICHER_ABOVE
                    or (misfits[name] <= MAX_MISFIT and min(finite) > MAX_MISFIT)):
                passed_over.add(name)
        # said of the first comparison: a distinct-pole SOPDT found afterwards may fit closely
        first = ", ".join(k for k in misfits if k not in extra)
        notes.append(f"at first no compared structure ({first}) reproduced the cycles closely (best "
                     f"misfit {100 * min(finite):.3g} %), so {' and '.join(extra)} were identified too.")
    eligible = {k: v for k, v in results.items() if k not in passed_over}
    best, reason = _choose(eligible, misfits)
    # a richer structure passed over for the choice still counts as a model the data allow
    plausible = _plausible(results, misfits, best)
    if best is not None and best.gain_source == "fit" and not m.at_rest:
        best = _gain_across_structures(m, best, results, misfits, plausible, (method, gain, pid, method_options))
        results[best.structure] = best
    if best is not None:
        notes.extend(best.warnings)
        mis = misfits.get(best.structure, math.nan)
        if math.isfinite(mis) and mis > MAX_MISFIT:
            notes.append(f"no structure reproduces the recorded cycles well (best misfit {100 * mis:.3g} % "
                         f"with {best.structure}): a controller tuned on it may be wrong; record a longer, "
                         "cleaner test, or give the structure (--model).")
    return ModelComparison(experiment=m, results=results, misfits=misfits, best=best, reason=reason,
                           warnings=tuple(dict.fromkeys(notes)), plausible=plausible)


def _plausible(results: dict[str, Identification | str], misfits: dict[str, float],
               best: Identification | None) -> tuple[str, ...]:
    """The best structure, then the others that reproduce the data about as well as it or
    better (up to the tie band of `_choose` above it): models the data cannot tell apart,
    which advice must hold on."""
    if best is None:
        return ()
    ok = {k: misfits.get(k, math.nan) for k, v in results.items() if isinstance(v, Identification)}
    finite = {k: v for k, v in ok.items() if math.isfinite(v) and v <= MAX_MISFIT}
    if best.structure not in finite:
        return (best.structure,)
    ref = finite[best.structure]
    others = sorted((k for k, v in finite.items() if _ties(v, ref) and k != best.structure),
                    key=lambda k: finite[k])
    return (best.structure, *others)


def _gain_across_structures(m: MeasuredExperiment, best: Identification,
                            results: dict[str, Identification | str], misfits: dict[str, float],
                            plausible: tuple[str, ...], how: tuple[Any, Any, Any, Any]) -> Identification:
    """`best` with K's uncertainty covering the K of every structure that fits the cycles as well.

    With no rest point and K unknown, K rests on the shape of the cycles alone, and
    each structure reads a different K from the same shape (a repeated-pole SOPDT of
    a heater with two distinct lags can be 50 % low and tight). The SOPDT with two
    distinct lags, which nests FOPDT and the repeated-pole SOPDT, is identified too.
    K's one-sigma becomes the larger of its own combined with the spread of those K
    and their own one-sigma (a structure assumed, not confirmed, must not narrow K).
    """
    method, gain, pid, options = how
    others = [results[k] for k in plausible if k != best.structure]
    sop = results.get("sopdt")
    if isinstance(sop, Identification) and "T2" not in sop.parameters:
        alt = _one(m, "sopdt", method, gain, pid, True, options)
        if isinstance(alt, Identification) and _ties(waveform_misfit(m, alt), misfits[best.structure]):
            others.append(alt)
    fits = [o for o in others if isinstance(o, Identification)
            and not get_structure(o.structure).integrating and o.gain_source == "fit"]
    ks = [abs(o.parameters["K"]) for o in fits]
    k = abs(best.parameters["K"])
    sigma = best.uncertainty.get("K", math.nan)
    sigma = sigma if math.isfinite(sigma) else 0.0
    spread = max((abs(x - k) for x in ks), default=0.0)
    theirs = max((s for o in fits if math.isfinite(s := o.uncertainty.get("K", math.nan))), default=0.0)
    widened = max(math.hypot(sigma, spread), theirs)
    if not (math.isfinite(widened) and widened > 1.05 * sigma):
        return best
    low, high = min([k, *ks]), max([k, *ks])
    note = (f"K rests on the cycles' shape alone (no rest point): the structures that reproduce them "
            f"as well give K from {low:.4g} to {high:.4g} (one-sigma up to {theirs:.3g}); the "
            "uncertainty covers that. Give --operating-point U0,Y0 (a biased relay) or --gain for a "
            "measured K.")
    unc = {**best.uncertainty, "K": widened}
    return replace(best, uncertainty=unc, warnings=tuple(dict.fromkeys([*best.warnings, note])))


def _ties(misfit: float, reference: float) -> bool:
    """Whether `misfit` is within 20 % + 0.5 % of `reference`: a tie, the data cannot decide."""
    return misfit <= 1.2 * reference + 0.005


def _tied(misfits: dict[str, float]) -> list[str]:
    """The structures whose (finite) misfit ties with the lowest."""
    low = min(misfits.values())
    return [k for k, v in misfits.items() if _ties(v, low)]


def _distinct_sopdt(m: MeasuredExperiment, method: str, gain: Any, pid: Any, options: dict[str, Any] | None,
                    results: dict[str, Identification | str], misfits: dict[str, float]) -> bool:
    """Replace the repeated-pole SOPDT by the distinct-pole one when that reproduces the data better."""
    alt = _one(m, "sopdt", method, gain, pid, True, options)
    if not isinstance(alt, Identification):
        return False
    mis = waveform_misfit(m, alt)
    if misfits.get("sopdt", math.nan) <= mis:
        return False
    results["sopdt"], misfits["sopdt"] = alt, mis
    return True


def _has_t2(name: str) -> bool:
    return "T2" in get_structure(name).optional


def _one(m: MeasuredExperiment, name: str, method: str, gain: Any, pid: Any, distinct: bool,
         options: dict[str, Any] | None) -> Identification | str:
    try:
        return identify_measured(m, get_structure(name), method, gain=gain, pid=pid,
                                 distinct_poles=distinct, method_options=options)
    except RelayTuneError as exc:
        return str(exc)


def _looks_integrating(m: MeasuredExperiment, results: dict[str, Identification | str]) -> bool:
    fo = results.get("fopdt")
    if isinstance(fo, str):
        return "integrates" in fo or "implausible" in fo
    if isinstance(fo, Identification):
        t1 = fo.parameters.get("T1", 0.0)
        s1 = fo.uncertainty.get("T1", math.nan)
        return t1 > _INTEGRATING_LAG * float(m.cycle.period) or (math.isfinite(s1) and s1 > t1)
    return False


def _choose(results: dict[str, Identification | str], misfits: dict[str, float]
            ) -> tuple[Identification | None, str]:
    ok = {k: v for k, v in results.items() if isinstance(v, Identification)}
    if not ok:
        detail = "; ".join(f"{k}: {v}" for k, v in results.items())
        return None, f"no structure produced a model ({detail})"
    scored = {k: misfits.get(k, math.nan) for k in ok}
    finite = {k: v for k, v in scored.items() if math.isfinite(v)}
    if not finite:
        key = min(ok, key=lambda k: ok[k].residual if math.isfinite(ok[k].residual) else math.inf)
        return ok[key], f"{key}: the smallest residual of its method ({ok[key].residual:.3g})"
    # the simplest structure whose misfit is within 20 % (or 0.5 % absolute) of the best
    good = _tied(finite)
    key = min(good, key=lambda k: (_COMPLEXITY.get(k, 9), finite[k]))
    others = ", ".join(f"{k} {100 * v:.3g} %" for k, v in sorted(finite.items(), key=lambda kv: kv[1]))
    return ok[key], (f"{key}: its exact response reproduces the recorded cycles best for its simplicity "
                     f"(misfit {others})")
