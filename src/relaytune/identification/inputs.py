"""The plant input of a recorded relay experiment, reconstructed exactly from its switches.

A sampled ``u`` only says that the relay changed level somewhere in a sample
interval. The measurement located each change (:class:`relaytune.signals.RelaySwitches`):
at the crossing of the switching level for an analog comparator, at the first
sample showing the new level for a relay decided by firmware. This module turns
that into the input the methods integrate or simulate: a square wave for the
harmonics, steps for the exact time-domain response. A ``u`` with a continuous
part (a PID in parallel with the relay) is held between samples, with the relay's
own jumps placed at their instants.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from relaytune.identification.problem import Problem
from relaytune.identification.response import InputSteps

__all__ = ["input_steps", "is_two_level", "merged_before", "square_wave", "switch_times"]


def is_two_level(p: Problem) -> bool:
    """``u`` takes only the relay's two levels (within 2 % of the swing)."""
    rec, lc = p.recording, p.cycle
    if rec is None or rec.u is None or lc.switches is None:
        return False
    hi, lo = float(lc.u_high), float(lc.u_low)
    if not hi > lo:
        return False
    dist = np.minimum(np.abs(rec.u - hi), np.abs(rec.u - lo))
    return bool(np.count_nonzero(dist > 0.02 * (hi - lo)) <= 0.005 * rec.u.size)


def switch_times(p: Problem) -> NDArray[np.float64]:
    """Instants of the relay's level changes as the problem's switching says they happened."""
    sw = p.cycle.switches
    assert sw is not None
    assert p.recording is not None
    if p.switching == "sample":
        return p.recording.t[np.minimum(sw.sample, p.recording.n - 1)]
    return sw.time


def square_wave(p: Problem) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``(times, level after each change, level before the first)`` of a two-level relay output."""
    sw = p.cycle.switches
    assert sw is not None
    hi, lo = float(p.cycle.u_high), float(p.cycle.u_low)
    levels = np.where(sw.direction > 0, hi, lo)
    if sw.direction.size:
        initial = lo if sw.direction[0] > 0 else hi
    else:  # no switch seen: the level the recording starts at
        assert p.recording is not None
        assert p.recording.u is not None
        initial = float(p.recording.u[0])
    return switch_times(p), levels, initial


def input_steps(p: Problem, u0: float) -> InputSteps:
    """The plant input minus `u0` as steps, starting with the record (a step at its first sample).

    Before the record the input is taken to be `u0`; for a record that starts at
    rest at ``(u0, y0)`` this is exact, otherwise the free response absorbs it.
    """
    rec = p.recording
    assert rec is not None
    assert rec.u is not None
    t, u = rec.t, rec.u
    if is_two_level(p):
        times, levels, initial = square_wave(p)
        steps = np.diff(np.concatenate([[initial], levels]))
        return InputSteps(np.concatenate([[t[0]], times]), np.concatenate([[initial - u0], steps]))
    # held between samples (a digital PID in parallel with the relay), the relay's jumps at
    # their instants for an analog comparator
    du = np.diff(u)
    at = t[1:].copy()
    extra_t, extra_v = np.zeros(0), np.zeros(0)
    sw = p.cycle.switches
    if sw is not None and p.switching == "analog" and sw.time.size:
        jump = np.where(sw.direction > 0, 1.0, -1.0) * 2.0 * float(p.relay_height)
        k = np.clip(sw.sample - 1, 0, du.size - 1)
        np.subtract.at(du, k, jump)
        extra_t, extra_v = sw.time, jump
    times = np.concatenate([[t[0]], at, extra_t])
    vals = np.concatenate([[u[0] - u0], du, extra_v])
    order = np.argsort(times, kind="stable")
    keep = vals[order] != 0.0
    return InputSteps(times[order][keep], vals[order][keep])


def merged_before(steps: InputSteps, cut: float) -> InputSteps:
    """`steps` with those before `cut` summed into one step at `cut`.

    Exact for a fit with a free initial state that starts a dead time or more after
    `cut` (a relay's dead time is shorter than its half period): what the earlier steps
    leave at the window is their summed level plus a sum of the model's own modes, and
    the free state absorbs the modes. It keeps a long record's fit to the window's steps.
    """
    k = int(np.searchsorted(steps.times, cut))
    if k <= 1:
        return steps
    return InputSteps(np.concatenate([[cut], steps.times[k:]]),
                      np.concatenate([[float(steps.steps[:k].sum())], steps.steps[k:]]))
