"""Exact forward model of a relay limit cycle from the plant's state space.

The stationary oscillation is a periodic solution of ``x' = A x + B u(t - D)``
with ``u`` the relay output. Over one period the plant input is piecewise
constant, so the state is propagated exactly with matrix exponentials, and the
periodicity condition (``x(P) = x(0)``, or ``x(P/2) = -x(0)`` for a symmetric
relay) gives the initial state as a linear solve. The switching conditions
``y(0) = +eps`` (relay goes low) and ``y(t_low) = -eps`` (relay goes high) are
solved for the half periods with scipy root finders. This covers every plant
with a state space (any order, integrators, unstable poles) and every relay
(ideal, hysteresis, biased), and is the second algorithm against which the
closed forms of :mod:`relaytune.identification.exact` are tested.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import IdentificationError, InvalidParameterError, NoCrossoverError
from relaytune.plants import Plant
from relaytune.relay import Relay

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PredictedLimitCycle", "predict_limit_cycle"]


@dataclass(frozen=True)
class PredictedLimitCycle:
    """The exact stationary limit cycle of a plant under a relay.

    Time zero is a switch of the relay to its low level (the output rising
    through ``+eps``).

    Attributes
    ----------
    period, half_period_high, half_period_low : float
        Period and the time per period with the relay high / low (s).
    y_max, y_min, amplitude : float
        Output extremes (deviation from the operating point) and ``(y_max - y_min)/2``.
    time_to_peak : float
        Time from the switch at t = 0 to the output maximum (s).
    t, y, u : ndarray
        One period of the output and relay output on a uniform grid.
    other_periods : tuple of float
        Periods of the other periodic solutions found (unstable, or not reached from rest).
    note : str
        Why the choice among several solutions is uncertain ('' when it is not).
    """

    period: float
    half_period_high: float
    half_period_low: float
    y_max: float
    y_min: float
    amplitude: float
    time_to_peak: float
    t: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    other_periods: tuple[float, ...] = ()
    note: str = ""

    def plot(self, ax: Any = None) -> Figure:
        """Plot one period of ``y`` and ``u``; returns the :class:`matplotlib.figure.Figure`."""
        from relaytune._style import (
            MEASURED_COLOR,
            PALETTE,
            axis_label,
            figure_with_axes,
            legend_below,
        )

        fig, ax, made = figure_with_axes(ax, "wide")
        ax.plot(self.t, self.y, color=PALETTE["navy"], lw=1.6, label="y predicted")
        ax_u = ax.twinx()
        ax_u.plot(self.t, self.u, drawstyle="steps-post", color=MEASURED_COLOR, lw=1.0,
                  ls=(0, (5, 2)), label="u (relay)")
        ax.set_xlabel(axis_label("time since the relay switched", "s"))
        ax.set_ylabel(axis_label("output y", None))
        ax_u.set_ylabel(axis_label("input u", None))
        if made:
            legend_below(fig, [ax, ax_u])
        return fig


def _expm_small(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Matrix exponential of a tiny matrix: Taylor series with scaling and squaring.

    scipy's ``expm`` calls threaded BLAS, which costs milliseconds per 3x3 call
    on a busy machine; the plants here have at most a few states.
    """
    norm = float(np.abs(m).sum(axis=1).max()) if m.size else 0.0
    k = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = m / (2.0**k)
    term = np.eye(m.shape[0])
    out = term.copy()
    for j in range(1, 16):
        term = term @ a / j
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


class _Model:
    """Exact propagation of ``x' = A x + B v`` for piecewise-constant ``v``."""

    def __init__(self, plant: Plant):
        ss = plant.state_space()
        self.A, self.B, self.C, self.Dff = ss.A, ss.B, ss.C, ss.Dff
        self.D = ss.dead_time
        self.n = self.A.shape[0]
        self._m = np.zeros((self.n + 1, self.n + 1))
        self._cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def phi_gamma(self, tau: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        hit = self._cache.get(tau)
        if hit is not None:
            return hit
        m = self._m
        m[: self.n, : self.n] = self.A * tau
        m[: self.n, self.n] = self.B * tau
        e = _expm_small(m)
        out = (e[: self.n, : self.n].copy(), e[: self.n, self.n].copy())
        if len(self._cache) < 4096:
            self._cache[tau] = out
        return out

    def trajectory(self, x0: NDArray[np.floating[Any]], segs: list, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Output at increasing `times`, propagated step by step (uniform steps hit the cache)."""
        out = np.empty(times.size)
        x, t_now, j = x0.copy(), 0.0, 0
        for i, tau in enumerate(times):
            while t_now < tau:
                _a, b, lev = segs[j]
                end = min(b, tau)
                if end > t_now:
                    phi, gam = self.phi_gamma(end - t_now)
                    x = phi @ x + gam * lev
                    t_now = end
                if t_now >= b and j < len(segs) - 1:
                    j += 1
                elif t_now >= b:
                    break
            lev = segs[j][2]
            out[i] = float(self.C @ x + self.Dff * lev)
        return out

    def segments(self, t_low: float, period: float, low: float, high: float) -> list[tuple[float, float, float]]:
        """Plant-input segments ``(start, end, level)`` on ``[0, period)``."""

        def u_at(s: float) -> float:
            return low if (s % period) < t_low else high

        cuts = sorted({0.0, period, self.D % period, (t_low + self.D) % period})
        return [(a, b, u_at(0.5 * (a + b) - self.D)) for a, b in itertools.pairwise(cuts)
                if b - a > 0.0]

    def forced(self, segs: list[tuple[float, float, float]], until: float) -> NDArray[np.float64]:
        """State at `until` from x(0) = 0 under the segments."""
        x = np.zeros(self.n)
        for a, b, lev in segs:
            if a >= until:
                break
            phi, gam = self.phi_gamma(min(b, until) - a)
            x = phi @ x + gam * lev
        return x

    def state(self, x0: NDArray[np.floating[Any]], segs: list, tau: float) -> NDArray[np.floating[Any]]:
        x = x0.copy()
        for a, b, lev in segs:
            if a >= tau:
                break
            phi, gam = self.phi_gamma(min(b, tau) - a)
            x = phi @ x + gam * lev
        return x

    def output(self, x0: NDArray[np.floating[Any]], segs: list[tuple[float, float, float]], tau: float) -> float:
        x = self.state(x0, segs, tau)
        lev = segs[-1][2]
        for a, b, level in segs:
            if a <= tau < b:
                lev = level
                break
        return float(self.C @ x + self.Dff * lev)


def _symmetric_state(model: _Model, ph: float, h: float
                     ) -> tuple[NDArray[np.floating[Any]], list[tuple[float, float, float]]]:
    """Anti-periodic initial state for a symmetric relay with half period `ph`."""
    segs = model.segments(ph, 2.0 * ph, -h, h)
    half = [s for s in segs if s[0] < ph]
    half = [(a, min(b, ph), lev) for a, b, lev in half]
    phi, _ = model.phi_gamma(ph)
    rhs = -model.forced(half, ph)
    try:
        x0 = np.linalg.solve(np.eye(model.n) + phi, rhs)
    except np.linalg.LinAlgError:
        raise IdentificationError("the symmetric limit-cycle condition is singular for this plant.") from None
    return x0, segs


def _periodic_state(model: _Model, t_low: float, period: float, low: float, high: float
                    ) -> tuple[NDArray[np.floating[Any]], list[tuple[float, float, float]]]:
    segs = model.segments(t_low, period, low, high)
    phi, _ = model.phi_gamma(period)
    rhs = model.forced(segs, period)
    mat = np.eye(model.n) - phi
    if not np.all(np.isfinite(mat)):
        raise IdentificationError("the periodic state overflows: the loop has no bounded limit cycle.")
    if np.linalg.cond(mat) > 1e12:
        raise IdentificationError(
            "a biased relay around an integrating plant has no isolated periodic state; "
            "use a symmetric relay for integrating plants."
        )
    return np.linalg.solve(mat, rhs), segs


def _guess_half_period(plant: Plant) -> float:
    try:
        return math.pi / plant.phase_crossover()
    except NoCrossoverError:
        raise IdentificationError(
            f"`plant` {plant.spec} has no phase crossover, so a relay cannot sustain a limit cycle."
        ) from None


def _symmetric_candidates(model: _Model, h: float, eps: float, guess: float, narrow: bool = False
                          ) -> list[float]:
    """Half periods of every symmetric periodic solution consistent with the relay's switching."""
    from scipy.optimize import brentq

    def g(ph: float) -> float:
        with np.errstate(over="ignore", invalid="ignore"):
            x0, segs = _symmetric_state(model, ph, h)
            val = float(model.C @ x0 + model.Dff * segs[0][2]) - eps
        return val if math.isfinite(val) else math.nan

    # the physical cycle has P/2 > D (the output keeps moving for D after a switch);
    # shorter, unstable periodic solutions of the delay equation are skipped
    span, n = ((0.7, 1.4), 9) if narrow else ((0.05, 20.0), 121)
    lo = max(span[0] * guess, model.D * (1.0 + 1e-9))
    grid = np.geomspace(lo, max(span[1] * guess, 2.0 * lo), n)
    vals = [g(p) for p in grid]
    out: list[float] = []
    for i in range(len(grid) - 1):
        ph = math.nan
        if vals[i] == 0.0:
            ph = float(grid[i])
        elif vals[i] * vals[i + 1] < 0.0:  # False for NaN (overflowing unstable modes)
            ph = brentq(g, grid[i], grid[i + 1], xtol=1e-14 * guess, rtol=1e-15, maxiter=200)
        if not math.isfinite(ph):
            continue
        # a periodic solution is a relay cycle only if y stays on its side between the switches
        x0, segs = _symmetric_state(model, ph, h)
        ys = model.trajectory(x0, segs, np.linspace(0.0, ph, 48)[1:-1])
        if np.min(ys) > -eps - 1e-9 * max(1.0, abs(h)):
            out.append(float(ph))
            if narrow:
                return out
    return out


def _reached_from_rest(plant: Plant, relay: Relay, halves: list[float]) -> tuple[float, str]:
    """The half period the loop settles to when started from rest (a short exact simulation)."""
    from relaytune.relay import simulate_relay_experiment

    longest, shortest = 2.0 * max(halves), 2.0 * min(halves)
    dt = shortest / 200.0
    duration = 40.0 * longest
    steps = duration / dt
    if steps > 2e6:  # keep it short: a coarser grid still tells cycles a factor apart
        dt = duration / 2e6
    exp = simulate_relay_experiment(plant, relay, dt=dt, duration=duration)
    st = np.asarray(exp.switch_times)
    st = st[st > 0.5 * duration]
    if st.size < 5:
        return halves[0], "the simulation from rest did not settle into a cycle"
    half = float(np.median(np.diff(st)))
    best = min(halves, key=lambda hp: abs(math.log(hp / half)))
    if abs(best / half - 1.0) > 0.05:
        return best, (f"the loop started from rest oscillates with a half period of {half:.6g} s, "
                      "which matches no exact symmetric cycle closely")
    return best, ""


def _solve_symmetric(model: _Model, h: float, eps: float, guess: float, narrow: bool = False) -> float:
    found = _symmetric_candidates(model, h, eps, guess, narrow)
    if found:
        return found[0]
    if narrow:
        return _solve_symmetric(model, h, eps, guess, narrow=False)
    raise IdentificationError("no symmetric relay limit cycle was found for this plant and relay.")


def predict_limit_cycle(
    plant: Plant, relay: Relay | None = None, *, n_grid: int = 512, period_guess: float | None = None
) -> PredictedLimitCycle:
    """Compute the exact stationary relay limit cycle of `plant` (second algorithm and test oracle).

    Parameters
    ----------
    plant : Plant
        Any relaytune plant with a state space.
    relay : Relay, optional
        Ideal, hysteresis or biased relay (default ideal, height 1). Levels are
        deviations from the operating point and the setpoint is the operating point.
    n_grid : int
        Samples of the returned period.
    period_guess : float, optional
        A rough period to start the root search from (default from the phase crossover).

    Returns
    -------
    PredictedLimitCycle

    Raises
    ------
    IdentificationError
        If no limit cycle exists (e.g. an unstable plant with too long a dead time).

    Examples
    --------
    >>> import math
    >>> from relaytune.identification.forward import predict_limit_cycle
    >>> from relaytune.plants import FOPDT
    >>> lc = predict_limit_cycle(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0))
    >>> abs(lc.amplitude - (1 - math.exp(-1))) < 1e-8     # K h (1 - e^{-D/T1})
    True
    >>> abs(lc.period - 2 * math.log(2 * math.e - 1)) < 1e-9   # 2 T1 ln(2 e^{D/T1} - 1)
    True
    """
    from scipy.optimize import minimize_scalar, root

    if not isinstance(plant, Plant):
        raise InvalidParameterError(f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
    relay = Relay() if relay is None else relay
    if not isinstance(relay, Relay):
        raise InvalidParameterError(f"`relay` must be a Relay; got {type(relay).__name__}.")
    model = _Model(plant)
    eps = relay.hysteresis
    high, low = relay.high, relay.low
    guess = period_guess / 2.0 if period_guess else _guess_half_period(plant)
    others: tuple[float, ...] = ()
    note = ""
    if relay.bias == 0.0 and period_guess is None:
        found = _symmetric_candidates(model, relay.amplitude, eps, guess)
        if not found:
            raise IdentificationError("no symmetric relay limit cycle was found for this plant and relay.")
        ph = found[0]
        if len(found) > 1:
            # several periodic solutions: the one the loop reaches from rest is the cycle (the
            # others are unstable, or reached only from special initial states)
            ph, note = _reached_from_rest(plant, relay, found)
            others = tuple(2.0 * hp for hp in found if hp != ph)
        t_low = t_high = ph
        x0, segs = _symmetric_state(model, ph, relay.amplitude)
    elif relay.bias == 0.0:
        ph = _solve_symmetric(model, relay.amplitude, eps, guess, narrow=True)
        t_low = t_high = ph
        x0, segs = _symmetric_state(model, ph, relay.amplitude)
    else:
        if not (high > 0 > low):
            raise IdentificationError(
                f"a biased relay must straddle the operating point (high > 0 > low); got "
                f"high={high}, low={low}."
            )

        def eqs(z: NDArray[np.float64]) -> list[float]:
            tl, th = np.exp(np.clip(z, -50.0, 50.0))
            with np.errstate(over="ignore", invalid="ignore"):
                try:
                    x0, segs = _periodic_state(model, tl, tl + th, low, high)
                except IdentificationError:
                    return [1e6, 1e6]
                out = [model.output(x0, segs, 0.0) - eps, model.output(x0, segs, tl) - (-eps)]
            return [v if math.isfinite(v) else 1e6 for v in out]

        start = 2.0 * guess
        # lag-dominant loops split the period like the levels; dead-time-dominant ones evenly
        starts = [(start * high / (high - low), start * -low / (high - low)), (guess, guess),
                  (guess * 1.5, guess * 0.75), (guess * 0.75, guess * 1.5)]
        sol = None
        for z0 in starts:
            trial = root(eqs, np.log(z0), method="hybr", options={"xtol": 1e-13})
            if trial.success and max(abs(v) for v in eqs(trial.x)) <= 1e-9 * max(1.0, relay.amplitude):
                sol = trial
                break
        if sol is None:
            raise IdentificationError(
                "no biased-relay limit cycle was found for this plant and relay (the root search "
                "did not converge from any start)."
            )
        t_low, t_high = (float(v) for v in np.exp(sol.x))
        x0, segs = _periodic_state(model, t_low, t_low + t_high, low, high)
    period = t_low + t_high
    t = np.linspace(0.0, period, n_grid, endpoint=False)
    y = model.trajectory(x0, segs, t)
    u = np.where(t < t_low, low, high)
    i_max, i_min = int(np.argmax(y)), int(np.argmin(y))
    dt = period / n_grid

    def refine(i: int, sign: float) -> tuple[float, float]:
        res = minimize_scalar(lambda s: -sign * model.output(x0, segs, s % period),
                              bounds=(t[i] - dt, t[i] + dt), method="bounded",
                              options={"xatol": 1e-12 * period})
        return float(res.x % period), -sign * float(res.fun)

    tp, y_max = refine(i_max, 1.0)
    _, y_min = refine(i_min, -1.0)
    y_max, y_min = max(y_max, float(y.max())), min(y_min, float(y.min()))
    for arr in (t, y, u):
        arr.setflags(write=False)
    return PredictedLimitCycle(
        period=period, half_period_high=t_high, half_period_low=t_low, y_max=y_max, y_min=y_min,
        amplitude=(y_max - y_min) / 2.0, time_to_peak=tp, t=t, y=y, u=u, other_periods=others,
        note=note,
    )
