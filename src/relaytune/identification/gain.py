"""The static gain from a biased relay: ``K = (mean y - y0)/(mean u - u0)`` over whole periods.

The k = 0 harmonic of ``Y = G U`` (Shen, Wu & Yu 1996): exact for any stable
LTI plant in a stationary cycle, whatever the relay. It needs the rest point
``(u0, y0)`` and a relay whose mean output differs from ``u0``; a cycle whose mean
input equals the rest input is what an integrating process does (it can only
settle there), so the ratio is then refused with that hint.

Its standard error is the spread of the per-cycle ratios combined with, for a
quantised ``y``, the quantisation error of one cycle's mean, ``q / sqrt(12 M)``
for an ADC step ``q`` and ``M`` samples per period: a cycle sampled in step with
the grid repeats its quantisation error every cycle, so that error does not
average out over the cycles, and their spread does not show it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from relaytune.identification.cycle_harmonics import cycle_harmonics
from relaytune.identification.inputs import is_two_level, square_wave
from relaytune.identification.problem import Problem
from relaytune.signals.switching import estimate_quantization

__all__ = ["biased_relay_gain"]


def biased_relay_gain(p: Problem
                      ) -> tuple[float | None, NDArray[np.float64] | None, float, str | None]:
    """``(K, per-cycle K, one-sigma of K, note)`` of a biased relay test; K None when undefined.

    `p` is the direct-acting view; the gain returned is then positive. The one-sigma
    is NaN from a single cycle (one mean has no spread to tell its error by).
    """
    nan = math.nan
    if p.symmetric or p.operating_point is None or not p.has_waveform or p.structure.integrating:
        return None, None, nan, None
    rec, lc = p.recording, p.cycle
    assert rec is not None
    assert rec.u is not None
    u0, y0 = p.operating_point
    sw = square_wave(p) if is_two_level(p) and p.pid is None else None
    ch = cycle_harmonics(rec.t, rec.y, rec.u, lc.cycle_starts, (1,), switches=sw)
    du = ch.u_mean - u0
    if float(np.abs(du.mean())) < 0.02 * p.relay_height:
        return None, None, nan, (
            "the relay's mean output over the cycles equals the rest input, as for an integrating "
            "process (it settles only there): the biased-relay gain is undefined; consider "
            "--model ipdt or ifopdt, or check --operating-point.")
    k = float((ch.y_mean.mean() - y0) / du.mean())
    per = (ch.y_mean - y0) / du
    if not (math.isfinite(k) and k > 0):
        return None, None, nan, (
            f"the biased-relay gain (mean y - y0)/(mean u - u0) = {k:.4g} is not positive for this "
            "relay's action: check --operating-point (u0, y0 at rest).")
    return k, per, _standard_error(per, float(np.abs(du.mean())), rec.y, p.samples_per_period), None


def _standard_error(per: NDArray[np.float64], du: float, y: NDArray[np.float64], samples: float) -> float:
    """The per-cycle ratios' standard error with one cycle's quantisation error (see the module)."""
    if per.size < 2:
        return math.nan
    sem = float(np.std(per, ddof=1) / math.sqrt(per.size))
    q = estimate_quantization(y[:200_000])
    quant = q / math.sqrt(12.0 * samples) / du if q > 0 and math.isfinite(samples) and samples > 0 else 0.0
    return math.hypot(sem, quant)
