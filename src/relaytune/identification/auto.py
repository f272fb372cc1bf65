"""Method selection for ``method='auto'``: the most accurate method the data allow, and why."""

from __future__ import annotations

from relaytune.identification.methods import get_method
from relaytune.identification.problem import Problem

__all__ = ["choose_method"]


def choose_method(problem: Problem) -> tuple[str, str]:
    """The method ``auto`` picks for `problem`, and the reason.

    Rules:

    * only the cycle's numbers (no waveform): ``exact`` (online: with the known PID);
    * a record that starts at rest, with K unknown or two lags sought: ``fit`` --
      the start-up transient identifies K and separates the lags from the dead
      time better than the stationary cycles alone;
    * recorded ``u`` and ``y`` with a known gain (given or from a biased relay), an
      integrating plant (its gain is identifiable at the oscillation frequency) or
      a PID in parallel: ``harmonic`` -- exact for any LTI plant and sampling,
      unbiased by noise, hysteresis and chattering, the most noise-robust estimator;
    * otherwise ``harmonic`` with K from the higher harmonics (its uncertainty says
      how well that worked).

    Examples
    --------
    >>> from relaytune.identification import identify_from_values
    >>> identify_from_values(0.5, 4.0, 1.0, method="auto").method
    'exact'
    """
    s = problem.structure

    def pick(name: str, why: str) -> tuple[str, str]:
        return name, f"auto chose '{name}': {why}. Method: {get_method(name).summary}"

    if not problem.has_waveform:
        return pick("exact", "no plant input u was recorded, so only the limit cycle's amplitude and "
                    "period (and relay settings) are available")
    if problem.at_rest and problem.pid is None and s.name != "ufopdt" and (
            problem.gain is None or problem.distinct_poles):
        why = ("K is unknown and " if problem.gain is None else "two lags and a dead time are sought and ")
        return pick("fit", why + "the record starts at rest, so the start-up transient is data too: it "
                    "identifies K with the lags and separates the lags from the dead time better than "
                    "the cycles alone")
    if problem.gain is not None or s.integrating or problem.pid is not None:
        why = ("the plant input u was recorded"
               + (" (online scheme: u includes the PID output)" if problem.pid is not None else "")
               + " and K is " + ("known" if problem.gain is not None else "identifiable at w")
               + ", so the harmonic estimate is exact and the most robust to noise")
        return pick("harmonic", why)
    return pick("harmonic", "K is unknown and the record does not start at rest: K comes from the "
                "higher harmonics (poorly determined for lag-dominant plants; see the uncertainty)")
