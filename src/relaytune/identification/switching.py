"""Did the relay switch at the crossing (analog) or at the samples (firmware)?

The two leave the same logged samples: at a change to the low level the
previous sample of ``y`` is below the threshold and the next one above it,
either way. What differs is when the plant's input changed, inside the interval
or at its end, and that shows in the response: the exact model driven by the
right input reproduces the record better. When the record states it (sidecar,
option) that is used; otherwise both are fitted and the better one kept if the
difference is clear. When it is not (noise hides it), the choice moves the dead
time by up to half a sample: the record's source decides (an oscilloscope looks
at an analog comparator; a log without a sidecar at dense sampling is treated
as analog, at coarse sampling as firmware) and the warning says so.
"""

from __future__ import annotations

import math

from relaytune.exceptions import IdentificationError
from relaytune.identification.experiment import MeasuredExperiment
from relaytune.identification.inputs import input_steps, is_two_level, merged_before
from relaytune.identification.structures import Structure, get_structure
from relaytune.identification.waveform import fit_response
from relaytune.relay import PID

__all__ = ["resolve_switching"]

#: residuals closer than this ratio do not tell the two interpretations apart
_CLEAR = 0.9
#: at or above this many samples per period the interpretation moves D by < 0.1 % of the period
_DENSE = 500.0
#: the better interpretation must reproduce the record this well (relative RMS) to count
_GOOD_FIT = 0.05
#: samples enough to compare the two interpretations (the steps stay exact on any grid)
_EVAL_SAMPLES = 6000
#: settled cycles, the last of the record, over which they are compared at least (more when
#: `_EVAL_SAMPLES` samples span more)
_CYCLES = 12


def _residual(m: MeasuredExperiment, structure: Structure, switching: str, start: dict,
              distinct: bool) -> float:
    p = m.problem(structure, switching=switching, distinct_poles=distinct)
    rec, lc = p.recording, p.cycle
    assert rec is not None
    period = float(lc.period)
    # the last few settled cycles, densely: the two interpretations differ within a sample of
    # each switch, which a record thinned to a few samples a cycle would no longer show
    span = max(_CYCLES * period, _EVAL_SAMPLES * float(rec.dt))  # a short record: all of it
    t0 = max(float(lc.cycle_starts[0]), float(rec.t[0]) + period, float(rec.t[-1]) - span)
    i0 = int(rec.t.searchsorted(t0))
    stride = max(1, (rec.n - i0) // _EVAL_SAMPLES + 1)
    t, y = rec.t[i0::stride], rec.y[i0::stride]
    u0 = p.operating_point[0] if p.operating_point is not None else float(lc.relay_bias)
    steps = merged_before(input_steps(p, u0), t0 - period)
    fit = fit_response(structure.name, t, y, steps, start, gain=None, y0=None,
                       free_state=True, distinct_poles=distinct, max_evaluations=80)
    return fit.residual



def resolve_switching(m: MeasuredExperiment, structure: Structure, *, pid: PID | None = None) -> tuple[str, list[str]]:
    """The switching to use for `structure`, and what the user should know about the choice."""
    if m.switching_source in ("given", "metadata") or m.from_values or m.recording is None:
        return m.switching, []
    cache = m.cache.get(("switching", structure.name))
    if cache is not None:
        return cache
    probe = m.problem(structure)
    out: tuple[str, list[str]]
    per_period = probe.samples_per_period
    if not is_two_level(probe) or pid is not None or not probe.has_waveform:
        out = ("analog", [])
    else:
        cached = m.cache.get("switching")
        if cached is None:
            cached = _detect(m, per_period)
            m.cache["switching"] = cached
        out = cached
    m.cache[("switching", structure.name)] = out
    return out


def _detect(m: MeasuredExperiment, per_period: float) -> tuple[str, list[str]]:
    """Fit both interpretations with a flexible model (two lags and a dead time) and compare.

    A model too rigid for the plant would misfit both ways and the comparison would say
    nothing, so the SOPDT with distinct lags is used whatever structure is identified
    later; the answer counts only if the better interpretation fits well and clearly better.
    """
    from relaytune.identification.harmonic import harmonic_start

    fallback = "analog" if (per_period >= _DENSE or m.info.source == "oscilloscope") else "sample"
    s = get_structure("sopdt")
    try:
        start = harmonic_start(m.problem(s, switching=fallback, distinct_poles=True))
        ra = _residual(m, s, "analog", start, True)
        rs = _residual(m, s, "sample", start, True)
    except IdentificationError:
        return fallback, []
    dt = m.cycle.dt
    if math.isfinite(ra) and math.isfinite(rs) and min(ra, rs) < _GOOD_FIT:
        if rs < _CLEAR * ra:
            note = (f"the relay switched at the samples (firmware-style), as the response shows "
                    f"(residual {rs:.3g} against {ra:.3g} for an analog comparator); give --switching "
                    "to override.")
            return "sample", [note]
        if ra < _CLEAR * rs:
            return "analog", []
    if per_period >= _DENSE:
        return "analog", []
    note = (f"whether the relay switched at the samples or between them cannot be told from these data "
            f"({per_period:.0f} samples per period); taken as "
            f"{'at the samples' if fallback == 'sample' else 'analog'}, which moves D by up to half a "
            f"sample ({0.5 * dt:.3g} s): give --switching analog|sample if you know.")
    return fallback, [note]
