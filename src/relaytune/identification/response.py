"""The exact response of a model to a piecewise-constant input, at the sample times.

A relay's output changes only at its switches, so the plant input is a
constant plus a few steps ``dv_j`` at instants ``b_j``: at the crossing inside a
sample interval for an analog comparator, on the sample grid for a relay
decided by firmware. The model's output is then the superposition of its step
responses, delayed by the dead time,

    y(t_n) = sum_j dv_j S(t_n - b_j - D),

and every structure's step response ``S`` is a few closed-form terms: a step, a
ramp (integrators) and exponential modes ``e^{lambda tau}`` (``tau e^{lambda tau}``
for a double pole). Each mode is summed over the switches by a first-order
recursion on the uniform evaluation grid, so one response costs O(samples +
switches), and it is exact for any sampling: no interpolation of the input, no
quadrature, no Padé. The free response of an unknown initial state (a record
that does not start at rest) spans the same modes plus a constant:
:func:`free_response_basis`.

The unstable FOPDT is left out on purpose: its growing mode cannot be summed
forward in floating point over many time constants (the harmonic method,
which works on the periodic cycle, identifies it).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import IdentificationError

__all__ = ["TIME_DOMAIN_STRUCTURES", "InputSteps", "free_response_basis", "step_response_sum"]

#: structures whose response this module computes (the unstable FOPDT is not among them)
TIME_DOMAIN_STRUCTURES = ("fopdt", "sopdt", "ipdt", "ifopdt", "usopdt", "sopdtz")
#: relative separation of two lags below which they are treated as a double pole
_DOUBLE_POLE = 1e-6


@dataclass(frozen=True, slots=True)
class InputSteps:
    """A piecewise-constant input as steps: ``v(t) = sum_j steps[j] H(t - times[j])``.

    Attributes
    ----------
    times : ndarray
        Step instants in seconds, increasing.
    steps : ndarray
        Step sizes (input units; deviations from the operating point).
    """

    times: NDArray[np.float64]
    steps: NDArray[np.float64]


def _modes(structure: str, p: dict[str, float]) -> tuple[float, float, list[tuple[complex, complex, complex]]]:
    """Unit-gain step response as ``(step, ramp, [(lambda, c0, c1), ...])``.

    ``S(tau) = step + ramp tau + Re sum (c0 + c1 tau) e^{lambda tau}`` for ``tau >= 0``;
    ``lambda`` is complex for an underdamped pair (one term stands for both poles).
    """
    if structure == "fopdt":
        return 1.0, 0.0, [(-1.0 / p["T1"], -1.0, 0.0)]
    if structure == "ipdt":
        return 0.0, 1.0, []
    if structure == "ifopdt":
        t1 = p["T1"]
        return -t1, 1.0, [(-1.0 / t1, t1, 0.0)]
    if structure in ("sopdt", "sopdtz"):
        t1 = p["T1"]
        t2 = p.get("T2", t1)
        modes: list[tuple[complex, complex, complex]]
        if abs(t1 - t2) <= _DOUBLE_POLE * (t1 + t2):
            t = 0.5 * (t1 + t2)
            modes = [(-1.0 / t, -1.0, -1.0 / t)]
        else:
            modes = [(-1.0 / t1, -t1 / (t1 - t2), 0.0), (-1.0 / t2, t2 / (t1 - t2), 0.0)]
        if structure == "sopdtz":
            modes = _with_zero(modes, p["T0"])
        return 1.0, 0.0, modes
    if structure == "usopdt":
        t, z = p["T1"], p["zeta"]
        if abs(z - 1.0) <= _DOUBLE_POLE:
            return 1.0, 0.0, [(-1.0 / t, -1.0, -1.0 / t)]
        if z > 1.0:  # overdamped: two real poles
            r = math.sqrt(z * z - 1.0)
            l1, l2 = (-z + r) / t, (-z - r) / t
            return 1.0, 0.0, [(l1, l2 / (l1 - l2), 0.0), (l2, -l1 / (l1 - l2), 0.0)]
        wd = math.sqrt(1.0 - z * z) / t
        # S = 1 - e^{-z tau/T} (cos(wd tau) + z/sqrt(1-z^2) sin(wd tau)) = 1 + Re(c e^{lambda tau})
        return 1.0, 0.0, [(complex(-z / t, wd), complex(-1.0, z / math.sqrt(1.0 - z * z)), 0.0)]
    raise IdentificationError(
        f"the time-domain response of model {structure!r} is not available; use the harmonic method."
    )


def _with_zero(modes: list[tuple[complex, complex, complex]], t0: float
               ) -> list[tuple[complex, complex, complex]]:
    """Modes of ``(-T0 s + 1) G(s)``: the step response ``S - T0 S'`` (S(0) = 0, relative degree 2)."""
    out = []
    for lam, c0, c1 in modes:
        # d/dtau (c0 + c1 tau) e^{lam tau} = (c1 + lam c0 + lam c1 tau) e^{lam tau}
        out.append((lam, c0 - t0 * (c1 + lam * c0), c1 - t0 * lam * c1))
    return out


def _grid(t_eval: ArrayLike) -> tuple[NDArray[np.float64], float, float]:
    t = np.asarray(t_eval, dtype=np.float64)
    if t.size < 2:
        raise IdentificationError("the evaluation grid needs at least two times.")
    dt = float(t[1] - t[0])
    steps = np.diff(t)
    if not dt > 0 or float(np.max(np.abs(steps - dt))) > 1e-6 * dt:
        raise IdentificationError(
            "the exact response needs uniformly spaced times; the record was not resampled "
            "(read it with relaytune.io.read_experiment, which resamples irregular data)."
        )
    return t, float(t[0]), dt


def _mode_sums(lam: complex, tau: NDArray[np.float64], first: NDArray[np.intp], dv: NDArray[np.float64],
               n: int, dt: float, with_tau: bool
               ) -> tuple[NDArray[np.inexact[Any]], NDArray[np.inexact[Any]]]:
    """``A_n = sum dv e^{lam (t_n - c)}`` and ``B_n = sum dv (t_n - c) e^{lam (t_n - c)}`` over c <= t_n.

    Between two grid indices where steps arrive, ``A`` and ``B`` only decay:
    ``A(s + k) = r^k A(s)`` and ``B(s + k) = r^k (B(s) + k dt A(s))`` with
    ``r = e^{lam dt}``, so the sums are computed at the (few) arrival indices and
    filled in between, never raising ``r`` to a negative power. A record whose
    input changes at every sample (a PID in parallel) uses a first-order filter.
    Complex `lam` (an underdamped pair) gives complex sums.
    """
    e = np.exp(lam * tau)
    dtype = np.complex128 if isinstance(lam, complex) else np.float64
    pa = _scatter(first, dv * e, n)
    pb = _scatter(first, dv * tau * e, n) if with_tau else None
    arrivals = np.flatnonzero(pa != 0.0) if pb is None else np.flatnonzero((pa != 0.0) | (pb != 0.0))
    if arrivals.size > n // 8:
        return _filtered(lam, dt, pa, pb)
    a = np.zeros(n, dtype=dtype)
    b = np.zeros(n, dtype=dtype) if with_tau else np.zeros(0, dtype=dtype)
    if arrivals.size == 0:
        return a, b
    # values right after each arrival: carry the previous one forward, add the new steps
    va = np.empty(arrivals.size, dtype=dtype)
    vb = np.empty(arrivals.size, dtype=dtype)
    prev_a: complex = 0.0
    prev_b: complex = 0.0
    prev_i = int(arrivals[0])
    step_decay = cmath.exp(lam * dt) if isinstance(lam, complex) else math.exp(lam * dt)
    for j, i in enumerate(arrivals.tolist()):
        k = i - prev_i
        decay = step_decay ** k
        cur_a = prev_a * decay + pa[i]
        cur_b = (prev_b + k * dt * prev_a) * decay + (pb[i] if pb is not None else 0.0)
        va[j], vb[j] = cur_a, cur_b
        prev_a, prev_b, prev_i = cur_a, cur_b, i
    seg = np.repeat(np.arange(arrivals.size), np.diff(np.append(arrivals, n)))
    since = np.arange(int(arrivals[0]), n) - arrivals[seg]
    decay_n = np.exp(lam * dt * since)
    a[arrivals[0]:] = va[seg] * decay_n
    if with_tau:
        b[arrivals[0]:] = (vb[seg] + since * dt * va[seg]) * decay_n
    return a, b


def _scatter(index: NDArray[np.intp], values: NDArray[Any], n: int) -> NDArray[Any]:
    """``out[index] += values`` (real or complex) into an array of length `n`."""
    if np.iscomplexobj(values):
        return (np.bincount(index, weights=values.real, minlength=n)
                + 1j * np.bincount(index, weights=values.imag, minlength=n))
    return np.bincount(index, weights=values, minlength=n)


def _filtered(lam: complex, dt: float, pa: NDArray[np.inexact[Any]], pb: NDArray[np.inexact[Any]] | None
              ) -> tuple[NDArray[np.inexact[Any]], NDArray[np.inexact[Any]]]:
    """The recursions ``A_n = r A_{n-1} + pa_n``, ``B_n = r B_{n-1} + dt r A_{n-1} + pb_n``."""
    from scipy.signal import lfilter

    r = cmath.exp(lam * dt) if isinstance(lam, complex) else math.exp(lam * dt)
    a = lfilter([1.0], [1.0, -r], pa)
    if pb is None:
        return a, np.zeros(0)
    pb = pb.copy()
    pb[1:] += dt * r * a[:-1]
    return a, lfilter([1.0], [1.0, -r], pb)


def step_response_sum(structure: str, params: dict[str, float], inputs: InputSteps,
                      t_eval: ArrayLike) -> NDArray[np.float64]:
    """Exact model output at the uniform times `t_eval` for an input given as steps.

    Parameters
    ----------
    structure : str
        'fopdt', 'sopdt' (``T2`` optional), 'ipdt' or 'ifopdt'.
    params : dict
        ``K``, ``D`` and the lags; the output is ``K`` times the unit response.
    inputs : InputSteps
        The input's steps; the plant is at rest before the first one.
    t_eval : array_like
        Uniformly spaced evaluation times (s).

    Returns
    -------
    ndarray
        Output deviation at `t_eval`.

    Examples
    --------
    >>> import math
    >>> import numpy as np
    >>> from relaytune.identification.response import InputSteps, step_response_sum
    >>> steps = InputSteps(np.array([0.0, 2.3]), np.array([1.0, -2.0]))
    >>> y = step_response_sum("fopdt", {"K": 2.0, "T1": 1.5, "D": 0.4}, steps, [0.0, 2.0, 4.0])
    >>> exact = 2 * (1 - math.exp(-3.6 / 1.5)) - 4 * (1 - math.exp(-1.3 / 1.5))
    >>> bool(abs(y[2] - exact) < 1e-12), float(y[0])
    (True, 0.0)
    """
    t, t0, dt = _grid(t_eval)
    n = t.size
    step, ramp, modes = _modes(structure, params)
    c = np.asarray(inputs.times, dtype=np.float64) + params["D"]
    dv = np.asarray(inputs.steps, dtype=np.float64)
    # first grid index at or after each delayed step; steps after the grid do not matter
    first = np.searchsorted(t, c - 1e-12 * max(dt, abs(t0)), side="left")
    keep = first < n
    c, dv, first = c[keep], dv[keep], first[keep]
    tau = t[first] - c
    y = np.zeros(n)
    if step or ramp:
        cum_dv = np.cumsum(np.bincount(first, weights=dv, minlength=n))
        if step:
            y += step * cum_dv
        if ramp:
            y += ramp * (t * cum_dv - np.cumsum(np.bincount(first, weights=dv * c, minlength=n)))
    for lam, c0, c1 in modes:
        a, b = _mode_sums(lam, tau, first, dv, n, dt, with_tau=c1 != 0.0)
        y += np.real(c0 * a)
        if c1:
            y += np.real(c1 * b)
    return params["K"] * y


def free_response_basis(structure: str, params: dict[str, float], t_eval: ArrayLike
                        ) -> NDArray[np.float64]:
    """Columns spanning the free response of an unknown initial state, plus a constant.

    For a record that does not start at rest, the output is the forced response
    plus a combination of these columns (exact for ``t >= t_eval[0] + D``, when
    inputs from before the record no longer arrive): a constant (the operating
    level, and an integrator's initial state) and each mode ``e^{lambda (t - t0)}``
    (``(t - t0) e^{lambda (t - t0)}`` too for a double pole), scaled to at most 1.

    Examples
    --------
    >>> import numpy as np
    >>> free_response_basis("sopdt", {"K": 1.0, "T1": 2.0, "D": 0.1}, np.linspace(0, 4, 5)).shape
    (5, 3)
    """
    t, t0, _ = _grid(t_eval)
    tau = t - t0
    _, _, modes = _modes(structure, params)
    cols = [np.ones_like(t)]
    for lam, _c0, c1 in modes:
        e = np.exp(lam * tau)
        parts = [e.real, e.imag] if isinstance(lam, complex) else [e]
        if c1:
            te = tau * e
            peak = float(np.max(np.abs(te))) or 1.0
            parts += [te.real / peak, te.imag / peak] if isinstance(lam, complex) else [te / peak]
        cols.extend(parts)
    return np.stack(cols, axis=1)
