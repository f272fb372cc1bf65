"""Step a plant through time exactly, one sample interval at a time: :class:`PlantStepper`.

For real-time use (an emulated rig, a hardware-in-the-loop test) where the input is not known
in advance. The input is piecewise constant; each interval ``[t_k, t_k + dt)`` is split at the
instants where the (delayed) input changes and each piece is propagated exactly with
``x <- e^{A tau} x + Gamma(tau) v`` from the zero-order-hold discretisation
(:mod:`relaytune.plants._discretize`). The dead time is a delay line of input changes, kept
in whole samples plus an exact fraction, never a Padé approximation, so a sequence of
:meth:`PlantStepper.step` calls reproduces :func:`relaytune.plants.simulate_response`.
"""

from __future__ import annotations

import math
from collections import OrderedDict, deque

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants._discretize import discretize, split_delay
from relaytune.plants.base import Plant, StateSpaceRealization

__all__ = ["PlantStepper"]

#: propagators kept per piece length (an analog switch makes pieces of arbitrary length)
_CACHE_SIZE = 64


class PlantStepper:
    """Advance `plant` exactly under a piecewise-constant input, interval by interval.

    Parameters
    ----------
    plant : Plant
        Any relaytune plant (dead time included).
    dt : float
        Length of one interval, seconds (> 0).
    operating_point : (float, float)
        ``(u0, y0)``: the plant is at rest at input `u0` and output `y0`; ``y = y0 + G (u - u0)``.

    Attributes
    ----------
    k : int
        Index of the current instant ``t_k = k dt``.

    Notes
    -----
    The stepper is a stateful simulation object (like an ODE integrator), not a result: one
    instance follows one experiment. Within the current interval, :meth:`output_at` probes the
    output at a fraction of it and :meth:`change_input` schedules an input change at a
    fraction (an analog comparator switching between samples); :meth:`step` then advances to
    the next instant. Changes reach the plant a dead time later.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT, PlantStepper
    >>> s = PlantStepper(FOPDT(2.0, 1.0, 0.25), 0.1)
    >>> ys = [s.step(1.0) for _ in range(50)]        # y(t_1), ..., y(t_50)
    >>> round(ys[-1], 6), round(float(2 * (1 - np.exp(-(5.0 - 0.25)))), 6)
    (1.982697, 1.982697)
    """

    __slots__ = ("_A", "_B", "_C", "_Dff", "_arrivals", "_cache", "_f", "_m", "_pending",
                 "_u_cmd", "_v_plant", "_x", "dt", "k", "u0", "y0")

    def __init__(self, plant: Plant, dt: float, *,
                 operating_point: tuple[float, float] = (0.0, 0.0)) -> None:
        if not isinstance(plant, Plant):
            raise InvalidParameterError(
                f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
        self.dt = check_positive("dt", dt, unit="seconds")
        try:
            u0, y0 = operating_point
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"`operating_point` must be a pair (u0, y0); got {operating_point!r}.") from None
        self.u0 = as_float("operating_point[0]", u0)
        self.y0 = as_float("operating_point[1]", y0)
        ss = plant.state_space()
        self._A, self._B, self._C, self._Dff = ss.A, ss.B, ss.C, float(ss.Dff)
        self._m, self._f = split_delay(ss.dead_time, self.dt)
        self._x = np.zeros(ss.A.shape[0])
        self._cache: OrderedDict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = OrderedDict()
        # input changes on their way through the dead time: (interval, fraction, deviation)
        self._arrivals: deque[tuple[int, float, float]] = deque()
        # changes scheduled inside the current interval: (fraction, deviation), ascending
        self._pending: list[tuple[float, float]] = []
        self._u_cmd = 0.0   # deviation of the latest commanded input
        self._v_plant = 0.0  # deviation the plant sees now
        self.k = 0

    @property
    def t(self) -> float:
        """The current instant ``k dt`` in seconds."""
        return self.k * self.dt

    @property
    def output(self) -> float:
        """The output at the current instant (just before any input change made at it)."""
        return self.y0 + float(self._C @ self._x) + self._Dff * self._v_plant

    def change_input(self, u: float, at: float = 0.0) -> None:
        """Set the input to `u` from the fraction `at` (0 <= at < 1) of the current interval.

        Changes inside one interval must come in increasing `at`; the input holds until the
        next change.
        """
        u = as_float("u", u)
        at = float(at)
        if not 0.0 <= at < 1.0:
            raise InvalidParameterError(f"`at` must satisfy 0 <= at < 1 (a fraction of dt); got {at!r}.")
        if self._pending and at < self._pending[-1][0]:
            raise InvalidParameterError(
                f"input changes must come in time order; got at={at!r} after "
                f"{self._pending[-1][0]!r}.")
        v = u - self.u0
        if self._pending and self._pending[-1][0] == at:
            self._pending[-1] = (at, v)
        elif v != (self._pending[-1][1] if self._pending else self._u_cmd):
            self._pending.append((at, v))

    def output_at(self, fraction: float) -> float:
        """The output at ``t_k + fraction dt`` (0 < fraction <= 1) with the scheduled inputs.

        A probe: the state does not advance (root finding for an analog comparator).
        """
        fraction = float(fraction)
        if not 0.0 < fraction <= 1.0:
            raise InvalidParameterError(f"`fraction` must satisfy 0 < fraction <= 1; got {fraction!r}.")
        x, v = self._advance(self._x.copy(), self._v_plant, self._changes_in_interval(), fraction)
        return self.y0 + float(self._C @ x) + self._Dff * v

    def step(self, u: float | None = None) -> float:
        """Advance to the next instant; with `u`, the input is `u` from the current instant on.

        Returns
        -------
        float
            The output at the new instant ``t_{k+1}``.
        """
        if u is not None:
            self.change_input(u, 0.0)
        changes = self._changes_in_interval()
        self._x, self._v_plant = self._advance(self._x, self._v_plant, changes, 1.0)
        for at, v in self._pending:
            # (interval, fraction) of the arrival, a dead time of m + f intervals later
            q = at + self._f
            whole = math.floor(q)
            self._arrivals.append((self.k + self._m + whole, q - whole, v))
            self._u_cmd = v
        self._pending.clear()
        # arrivals inside this interval were consumed by _advance; drop them now
        while self._arrivals and self._arrivals[0][0] <= self.k:
            self._arrivals.popleft()
        self.k += 1
        return self.output

    def retime(self, dt: float) -> None:
        """Continue with intervals of `dt` seconds from the current instant (state kept).

        Input changes on their way through the dead time keep their arrival instants; the
        interval count restarts at 0. Changes scheduled in the current interval must be
        stepped first.
        """
        dt = check_positive("dt", dt, unit="seconds")
        if self._pending:
            raise InvalidParameterError(
                "retime() needs the scheduled input changes to be stepped first; call step().")
        old = self.dt
        offsets = [((kk - self.k) + frac) * old for kk, frac, _ in self._arrivals]
        values = [v for _, _, v in self._arrivals]
        self.dt = dt
        ss_dead = (self._m + self._f) * old
        self._m, self._f = split_delay(ss_dead, dt)
        self._arrivals.clear()
        for off, v in zip(offsets, values, strict=True):
            q = off / dt
            whole = math.floor(q + 1e-9)
            self._arrivals.append((whole, max(q - whole, 0.0), v))
        self._cache.clear()
        self.k = 0

    # ---- internals ------------------------------------------------------------------------
    def _changes_in_interval(self) -> list[tuple[float, float]]:
        """Input changes reaching the plant inside the current interval, (fraction, deviation)."""
        out = [(frac, v) for (kk, frac, v) in self._arrivals if kk == self.k]
        if self._m == 0:
            # with less than one interval of dead time, changes made now arrive now too
            for at, v in self._pending:
                q = at + self._f
                if q < 1.0:
                    out.append((q, v))
        out.sort(key=lambda p: p[0])
        return out

    def _advance(self, x: NDArray[np.float64], v: float, changes: list[tuple[float, float]],
                 end: float) -> tuple[NDArray[np.float64], float]:
        pos = 0.0
        for frac, dv in changes:
            if frac >= end:
                break
            if frac > pos:
                x = self._propagate(x, v, frac - pos)
                pos = frac
            v = dv
        if end > pos:
            x = self._propagate(x, v, end - pos)
        return x, v

    def _propagate(self, x: NDArray[np.float64], v: float, fraction: float) -> NDArray[np.float64]:
        if x.size == 0:
            return x
        phi, gam = self._matrices(fraction)
        return phi @ x + gam * v

    def _matrices(self, fraction: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        hit = self._cache.get(fraction)
        if hit is not None:
            self._cache.move_to_end(fraction)
            return hit
        ss = StateSpaceRealization(A=self._A, B=self._B, C=self._C, Dff=self._Dff, dead_time=0.0)
        d = discretize(ss, fraction * self.dt)
        hit = (d.Phi, d.G2)
        self._cache[fraction] = hit
        if len(self._cache) > _CACHE_SIZE:
            self._cache.popitem(last=False)
        return hit
