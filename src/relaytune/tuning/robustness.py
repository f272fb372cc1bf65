"""Robustness of a PID loop from the exact frequency response (dead time included).

The loop transfer function is ``L(jw) = C(jw) G(jw)`` with the plant's exact
``G(jw) = G0(jw) e^{-j w D}`` and the filtered PID ``C = kp + ki/s + kd s/(tf s + 1)``.
Sensitivities ``S = 1/(1 + L)`` and ``T = L/(1 + L)`` are evaluated on a dense
logarithmic grid and their peaks refined with a bounded scalar search; margins come from
root-finding on the exact ``L(jw)``. Closed-loop stability is decided by the argument
principle (Nyquist): along ``w = 0+ .. inf`` the phase of ``1 + L`` must turn by
``pi (P + n0/2)``, with ``P`` the open-loop right-half-plane poles and ``n0`` the poles at
the origin. This holds with the dead time exact, where pole counting on a Padé model would
not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import check_positive
from relaytune.exceptions import InvalidParameterError, NoCrossoverError
from relaytune.plants import Plant
from relaytune.relay import PID

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["LoopAnalysis", "Margins", "evaluate_ms", "frequency_grid", "robustness"]

#: points per decade of the default grid
POINTS_PER_DECADE = 600
_P_ONLY = PID(kp=1.0)


@dataclass(frozen=True, slots=True)
class Margins:
    """Robustness measures of a loop ``L = C G``.

    Attributes
    ----------
    ms : float
        Maximum sensitivity ``max |1/(1+L)|`` (inverse of the stability margin).
    ms_frequency : float
        Frequency of ``ms`` in rad/s.
    mt : float
        Maximum complementary sensitivity ``max |L/(1+L)|``.
    mt_frequency : float
        Frequency of ``mt`` in rad/s.
    gm : float
        Gain margin ``1/|L|`` at the phase crossover with the smallest such value (inf if
        the phase never crosses -180 deg).
    phase_crossover : float
        Its frequency (rad/s), NaN if none.
    pm : float
        Phase margin in degrees, the smallest over the gain crossovers (inf if ``|L|``
        never crosses 1).
    gain_crossover : float
        Its frequency (rad/s), NaN if none.
    delay_margin : float
        Extra dead time (s) the loop tolerates: ``pm [rad] / gain_crossover``.
    stable : bool
        Closed-loop stability from the argument principle.
    """

    ms: float
    ms_frequency: float
    mt: float
    mt_frequency: float
    gm: float
    phase_crossover: float
    pm: float
    gain_crossover: float
    delay_margin: float
    stable: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``gm``, ``pm`` in degrees, ``ms``, ``mt``, frequencies, ``stable``)."""
        return {
            "ms": self.ms, "ms_frequency": self.ms_frequency, "mt": self.mt,
            "mt_frequency": self.mt_frequency, "gm": self.gm,
            "phase_crossover": self.phase_crossover, "pm": self.pm,
            "gain_crossover": self.gain_crossover, "delay_margin": self.delay_margin,
            "stable": self.stable,
        }

    def plot(self, plant: Plant, pid: PID, *, ax: Any = None) -> Figure:
        """Nyquist plot of ``L`` with the ``1/ms`` circle around -1; returns the figure."""
        from relaytune.tuning._plot import plot_nyquist

        return plot_nyquist(self, plant, pid, ax=ax)


def frequency_scale(plant: Plant) -> float:
    """A characteristic frequency of `plant` in rad/s (its phase crossover, if any)."""
    try:
        return float(plant.phase_crossover())
    except NoCrossoverError:
        return 1.0 / plant._slowest_time()


def frequency_grid(plant: Plant, *, decades_below: float = 4.0, decades_above: float = 3.0,
                   points_per_decade: int = POINTS_PER_DECADE) -> NDArray[np.float64]:
    """The dense logarithmic grid (rad/s) used for sensitivities and stability.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> w = frequency_grid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0))
    >>> bool(w[0] < 1e-3 < 1e2 < w[-1])
    True
    """
    w0 = frequency_scale(plant)
    n = int(points_per_decade * (decades_below + decades_above)) + 1
    return np.geomspace(w0 * 10.0**-decades_below, w0 * 10.0**decades_above, n)


def _open_loop_counts(plant: Plant, pid: PID) -> tuple[int, int]:
    """(right-half-plane poles, poles at the origin) of ``L = C G``."""
    den = np.trim_zeros(plant._polynomials()[1], "f")
    n_origin = 0
    while den.size > 1 and den[-1] == 0.0:
        den = den[:-1]
        n_origin += 1
    poles = np.roots(den) if den.size > 1 else np.array([])
    rhp = int(np.sum(poles.real > 0))
    return rhp, n_origin + (1 if pid.ki != 0.0 else 0)


def plant_sign(plant: Plant) -> float:
    """+1 or -1: the sign a stabilising controller's gain must have.

    The sign of the low-frequency gain (integrators included), flipped once per real
    right-half-plane pole: ``K/(T s - 1)`` has ``G(0) = -K`` but needs ``kp K > 1``.
    """
    den = np.trim_zeros(plant._polynomials()[1], "f")
    n = 0
    while den.size > 1 and den[-1] == 0.0:
        den = den[:-1]
        n += 1
    w0 = 1e-6 / plant._slowest_time()
    c = plant.frequency_response(w0) * (1j * w0) ** n
    rhp, _ = _open_loop_counts(plant, _P_ONLY)
    sign = 1.0 if float(np.real(c)) > 0 else -1.0
    return sign * (-1.0) ** rhp


def is_stable(w: NDArray[np.float64], loop: NDArray[np.complex128], rhp: int, n0: int) -> bool:
    """Nyquist test on a grid: does ``arg(1 + L)`` turn by ``pi (rhp + n0/2)``?"""
    f = 1.0 + loop
    if np.any(f == 0):
        return False
    ang = np.unwrap(np.angle(f))
    # the w -> 0+ limit of arg(1+L) is arg(c) - n0 pi/2, with L ~ c/(jw)^n0
    if n0 > 0:
        c = loop[0] * (1j * w[0]) ** n0
        start = math.pi * round(float(np.angle(c)) / math.pi) - n0 * math.pi / 2.0
        ang = ang + 2.0 * math.pi * round((start - ang[0]) / (2.0 * math.pi))
        ang0 = start
    else:
        ang0 = float(ang[0])
    turn = float(ang[-1]) - ang0
    return abs(turn - math.pi * (rhp + n0 / 2.0)) < math.pi / 2.0


def _refine_peak(fn: Any, w: NDArray[np.float64], vals: NDArray[np.float64]) -> tuple[float, float]:
    from scipy.optimize import minimize_scalar

    i = int(np.argmax(vals))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if hi <= lo:
        return float(vals[i]), float(w[i])
    res = minimize_scalar(lambda x: -fn(x), bounds=(lo, hi), method="bounded",
                          options={"xatol": lo * 1e-9})
    if -res.fun > vals[i]:
        return float(-res.fun), float(res.x)
    return float(vals[i]), float(w[i])


class LoopAnalysis:
    """Frequency-domain view of one plant in a PID loop: continuous, or sampled at ``h``.

    The plant's response on the analysis grid is computed once; :meth:`loop`,
    :meth:`stable` and :meth:`margins` then only evaluate the controller, which is what
    an optimiser varies.

    Parameters
    ----------
    plant : Plant
        The process.
    sample_time : float, optional
        Controller period in seconds: analyse the sampled loop exactly (see
        :mod:`relaytune.tuning.sampled`); None for the continuous loop.
    omega : ndarray, optional
        Grid in rad/s (continuous loop only); default :func:`frequency_grid`.
    points_per_decade : int
        Density of the default grid.
    """

    __slots__ = ("_sampled", "g", "n_int", "plant", "rhp", "sample_time", "w")

    def __init__(self, plant: Plant, sample_time: float | None = None, *,
                 omega: NDArray[np.float64] | None = None,
                 points_per_decade: int = POINTS_PER_DECADE) -> None:
        from relaytune.tuning.sampled import SampledPlant

        self.plant = plant
        self.sample_time = sample_time
        self._sampled = None
        if sample_time is None:
            self.w = (frequency_grid(plant, points_per_decade=points_per_decade) if omega is None
                      else np.asarray(omega, dtype=np.float64))
            self.g = plant.frequency_response(self.w)
        else:
            sp = SampledPlant(plant, sample_time)
            self._sampled = sp
            w0 = frequency_grid(plant, points_per_decade=2)[0]
            self.w = sp.grid(w0, points_per_decade=points_per_decade)
            self.g = sp(self.w)
        self.rhp, self.n_int = _open_loop_counts(plant, _P_ONLY)

    def plant_at(self, w: Any) -> Any:
        """The plant's (continuous or sampled) response at `w` rad/s."""
        return self.plant.frequency_response(w) if self._sampled is None else self._sampled(w)

    def controller_at(self, pid: PID, w: Any) -> Any:
        """The controller's (continuous or discrete) response at `w` rad/s."""
        if self.sample_time is None:
            return pid.frequency_response(w)
        from relaytune.tuning.sampled import sampled_controller_response

        return sampled_controller_response(pid, self.sample_time, w)

    def loop(self, pid: PID) -> NDArray[np.complex128]:
        """``L = C G`` on the grid."""
        return self.controller_at(pid, self.w) * self.g

    def stable(self, pid: PID, loop: NDArray[np.complex128] | None = None) -> bool:
        """Closed-loop stability by the Nyquist argument test."""
        lp = self.loop(pid) if loop is None else loop
        return is_stable(self.w, lp, self.rhp, self.n_int + (1 if pid.ki != 0.0 else 0))

    def margins(self, pid: PID) -> Margins:
        """Ms, Mt, gain, phase and delay margins, stability (peaks and crossings refined)."""
        from scipy.optimize import brentq

        w = self.w

        def loop_at(x: Any) -> Any:
            return self.controller_at(pid, x) * self.plant_at(x)

        loop = self.loop(pid)
        if self.sample_time is None:
            # a continuous grid ends a few decades above the plant's own scale; a fast
            # controller on a delay-free plant can still have |L| ~ 1 there: extend it until
            # the loop gain has died out, or the peaks of S and T would be cut off
            for _ in range(8):
                if abs(loop[-1]) < 1e-3:
                    break
                top = np.geomspace(w[-1], w[-1] * 10.0, POINTS_PER_DECADE + 1)[1:]
                w = np.concatenate([w, top])
                loop = np.concatenate([loop, loop_at(top)])
        sens = 1.0 / np.abs(1.0 + loop)
        comp = np.abs(loop) * sens
        ms, w_ms = _refine_peak(lambda x: 1.0 / abs(1.0 + loop_at(x)), w, sens)
        mt, w_mt = _refine_peak(lambda x: abs(loop_at(x)) / abs(1.0 + loop_at(x)), w, comp)
        stable = is_stable(w, loop, self.rhp, self.n_int + (1 if pid.ki != 0.0 else 0))

        gm, w_pc = math.inf, math.nan
        # a sampled loop is real at the Nyquist frequency: judge that end point by itself
        inner = w.size - 1 if self.sample_time is not None else w.size
        im = loop.imag[:inner]
        cand = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (loop.real[:inner - 1] < 0))
        if cand.size:
            # the smallest gain margin is at the crossing with the largest |L|: refine only that one
            i = int(cand[np.argmax(np.abs(loop[cand]))])
            wc = brentq(lambda x: float(np.imag(loop_at(x))), w[i], w[i + 1], xtol=1e-14 * w[i])
            gm, w_pc = float(1.0 / abs(loop_at(wc))), float(wc)
        if self.sample_time is not None and loop[-1].real < 0 and 1.0 / abs(loop[-1]) < gm:
            gm, w_pc = float(1.0 / abs(loop[-1])), float(w[-1])
        pm, w_gc = math.inf, math.nan
        mag = np.abs(loop) - 1.0
        for k in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
            wc = brentq(lambda x: float(abs(loop_at(x))) - 1.0, w[k], w[k + 1],
                        xtol=1e-14 * w[k])
            p = math.degrees(float(np.angle(loop_at(wc)))) + 180.0
            p = (p + 180.0) % 360.0 - 180.0
            if p < pm:
                pm, w_gc = p, float(wc)
        delay_margin = math.radians(pm) / w_gc if math.isfinite(pm) else math.inf
        return Margins(ms=ms, ms_frequency=w_ms, mt=mt, mt_frequency=w_mt, gm=gm,
                       phase_crossover=w_pc, pm=pm, gain_crossover=w_gc,
                       delay_margin=delay_margin, stable=stable)


def robustness(plant: Plant, pid: PID, *, omega: NDArray[np.float64] | None = None,
               sample_time: float | None = None) -> Margins:
    """Ms, Mt, gain and phase margins of ``pid`` on ``plant`` (dead time exact).

    Parameters
    ----------
    plant : Plant or control.TransferFunction
        The process (true plant or identified model); python-control systems are
        converted by :func:`relaytune.plants.as_plant`.
    pid : PID
        The controller, parallel form with derivative filter ``tf``.
    omega : ndarray, optional
        Frequency grid in rad/s for the continuous loop; default :func:`frequency_grid`
        (600 points per decade, four decades below and three above the plant's phase
        crossover).
    sample_time : float, optional
        Controller period in seconds: the margins of the *sampled* loop, exact (the
        discrete PID on the zero-order-hold plant, :mod:`relaytune.tuning.sampled`), up
        to the Nyquist frequency. Default: the continuous loop.

    Returns
    -------
    Margins

    Raises
    ------
    InvalidParameterError
        If `plant` or `pid` has the wrong type, or `omega` is given with `sample_time`.

    Notes
    -----
    Margins follow python-control's ``stability_margins`` conventions: the smallest gain
    margin over all phase crossovers and the smallest phase margin over all gain
    crossovers. See Åström & Hägglund, *Advanced PID Control* (2006), §4.4 for Ms.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> m = robustness(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=0.5, ki=0.5))
    >>> round(m.ms, 3), m.stable
    (1.59, True)
    >>> round(robustness(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=0.5, ki=0.5),
    ...                  sample_time=0.2).ms, 3)   # the hold costs robustness
    1.675
    """
    from relaytune.plants import as_plant

    plant = as_plant(plant)
    if not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(pid).__name__}.")
    if omega is not None and sample_time is not None:
        raise InvalidParameterError(
            "`omega` sets the continuous loop's grid; leave it out with `sample_time`."
        )
    if sample_time is not None:
        sample_time = check_positive("sample_time", sample_time, unit="seconds")
    return LoopAnalysis(plant, sample_time, omega=omega).margins(pid)


def evaluate_ms(pid: PID, plants: Sequence[Plant], *, sample_time: float | None = None
               ) -> tuple[float, ...]:
    """Ms of `pid` on each of `plants` (inf where it does not stabilise one).

    For advice that must hold on every model the data allow: a controller tuned on one of
    several models that reproduce a relay test equally well can be fragile on another.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> ms = evaluate_ms(PID(kp=0.5, ki=0.5), [FOPDT(1.0, 1.0, 1.0), FOPDT(1.0, 1.0, 4.0)])
    >>> round(ms[0], 3), ms[1]
    (1.59, inf)
    """
    out = []
    for plant in plants:
        m = robustness(plant, pid, sample_time=sample_time)
        out.append(float(m.ms) if m.stable else math.inf)
    return tuple(out)
