"""The plant protocol: a linear time-invariant process with dead time.

Every plant in relaytune is a small immutable object describing
``G(s) = G0(s) e^{-D s}`` where ``G0`` is rational and ``D >= 0`` is a pure
dead time. The dead time is always kept exact: frequency responses use
``e^{-j w D}`` and simulations use a delay line, never a Padé approximation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import InvalidParameterError, NoCrossoverError

if TYPE_CHECKING:
    import dataclasses

    import control

    from relaytune.plants._common import Realization

__all__ = ["Plant", "StateSpaceRealization"]


@dataclass(frozen=True, slots=True)
class StateSpaceRealization:
    """A state-space realisation ``x' = A x + B u(t - D)``, ``y = C x + Dff u(t - D)``.

    Attributes
    ----------
    A, B, C, Dff : ndarray
        Matrices of shapes (n, n), (n,), (n,), and a scalar feed-through.
    dead_time : float
        Input dead time ``D`` in seconds.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    Dff: float
    dead_time: float

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])


class Plant:
    """Base class of the process models (``G0(s) e^{-D s}``).

    Subclasses are frozen dataclasses that implement the private hooks
    ``_delay_free``, ``_realization``, ``_polynomials`` and ``_spec_items``.
    Public methods are shared here so every plant behaves the same way.
    """

    __slots__ = ()
    kind: ClassVar[str] = "plant"
    if TYPE_CHECKING:
        # every concrete plant is a dataclass: `dataclasses.replace` takes a Plant
        __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

        # a field of most plants, a constant property of others (the RC circuit's is 0)
        @property
        def dead_time(self) -> float:
            """Pure dead time ``D`` in seconds."""

    # ---- hooks for subclasses -------------------------------------------------------
    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        num, den = self._polynomials()
        return np.polyval(num, s) / np.polyval(den, s)

    def _realization(self) -> Realization:
        raise NotImplementedError

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        raise NotImplementedError

    def _spec_items(self) -> list[tuple[str, str]]:
        raise NotImplementedError

    def _time_constants(self) -> tuple[float, ...]:
        """Characteristic lag times in seconds (used for default steps and durations)."""
        raise NotImplementedError

    # ---- shared public behaviour ----------------------------------------------------
    @property
    def integrating(self) -> bool:
        """True if the plant has a pole at the origin."""
        den = self._polynomials()[1]
        return bool(abs(den[-1]) == 0.0)

    @property
    def stable(self) -> bool:
        """True if every pole of the delay-free part has a negative real part."""
        den = np.trim_zeros(self._polynomials()[1], "f")
        poles = np.roots(den) if den.size > 1 else np.array([])
        return bool(np.all(poles.real < 0))

    @property
    def static_gain(self) -> float:
        """``G(0)``; ``inf`` for an integrating plant (the sign of the gain is kept)."""
        num, den = self._polynomials()
        if den[-1] == 0.0:
            return float(np.copysign(np.inf, num[-1] if num[-1] != 0 else 1.0))
        return float(num[-1] / den[-1])

    @property
    def spec(self) -> str:
        """The plant spec string, e.g. ``'fopdt:K=1,T1=10,D=1'`` (parses back to an equal plant)."""
        items = ",".join(f"{k}={v}" for k, v in self._spec_items())
        return f"{self.kind}:{items}"

    def label(self, digits: int = 4) -> str:
        """The spec with every number to `digits` significant figures, for people.

        Examples
        --------
        >>> from relaytune.plants import FOPDT
        >>> FOPDT(gain=1.0000476420247886, time_constant=5.0, dead_time=0.123456).label()
        'fopdt:K=1,T1=5,D=0.1235'
        """
        def short(value: str) -> str:
            try:
                return f"{float(value):.{digits}g}"
            except ValueError:
                return value

        items = ",".join(f"{k}={';'.join(short(v) for v in str(v).split(';'))}" for k, v in self._spec_items())
        return f"{self.kind}:{items}"

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Evaluate ``G(j w)`` with the dead time exact.

        Parameters
        ----------
        omega : array_like
            Angular frequencies in rad/s.

        Returns
        -------
        ndarray of complex
            ``G(j omega)``, same shape as `omega`.

        Examples
        --------
        >>> import numpy as np
        >>> from relaytune.plants import FOPDT
        >>> g = FOPDT(gain=1.0, time_constant=1.0, dead_time=0.0)
        >>> complex(np.round(g.frequency_response(1.0), 6))
        (0.5-0.5j)
        """
        w = np.asarray(omega, dtype=np.float64)
        s = np.complex128(1j) * w
        return self._delay_free(s) * np.exp(-s * self.dead_time)

    def phase(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Continuous (unwrapped) phase of ``G(j w)`` in radians, including the dead time.

        The phase is unwrapped along a dense logarithmic grid from a very low
        frequency, so that it is continuous in ``omega`` (``-pi`` is the phase
        crossover, not ``+pi``).
        """
        w = np.atleast_1d(np.asarray(omega, dtype=np.float64))
        if np.any(w <= 0):
            raise InvalidParameterError("`omega` must be > 0 rad/s to define a phase.")
        lo = min(float(w.min()), 1e-6 / max(self._slowest_time(), 1e-12)) / 10.0
        grid = np.unique(np.concatenate([np.geomspace(lo, float(w.max()), 4000), w]))
        g = self._delay_free(1j * grid)
        ph = np.unwrap(np.angle(g)) - grid * self.dead_time
        # at w -> 0 a stable plant has phase 0 (or pi for negative gain); integrators -pi/2
        out = np.interp(w, grid, ph)
        return out.reshape(np.shape(omega))

    def phase_crossover(self) -> float:
        """The lowest frequency (rad/s) at which the phase of ``G(j w)`` reaches ``-pi``.

        Raises
        ------
        NoCrossoverError
            If the phase never reaches ``-pi`` (e.g. a first-order plant without dead time).
        """
        slow = self._slowest_time()
        w = np.geomspace(1e-4 / slow, 1e4 / self._fastest_time(), 6000)
        ph = self.phase(w) + np.pi
        idx = np.flatnonzero(ph <= 0)
        if idx.size == 0:
            raise NoCrossoverError(
                f"`plant` {self.spec} has no phase crossover: its phase never reaches -180 deg, "
                "so an ideal relay cannot make it oscillate."
            )
        i = int(idx[0])
        if i == 0:
            return float(w[0])
        return bracketed_root(lambda x: float(self.phase(x)[()]) + np.pi, float(w[i - 1]),
                              float(ph[i - 1]), float(w[i]), float(ph[i]))

    def ultimate_point(self) -> tuple[float, float]:
        """Exact ultimate gain ``Ku = 1/|G(j w180)|`` and period ``Pu = 2 pi / w180``."""
        w180 = self.phase_crossover()
        mag = float(np.abs(self.frequency_response(w180)))
        return 1.0 / mag, 2.0 * np.pi / w180

    def state_space(self) -> StateSpaceRealization:
        """A well-conditioned state-space realisation of the delay-free part.

        Lag cascades and the standard models use a series realisation of
        first-order lags, which stays accurate for widely spread time constants
        where a companion form of the expanded polynomial would not.
        """
        A, B, C, feed = self._realization()
        B = np.asarray(B, dtype=np.float64).ravel()
        if isinstance(feed, float):  # the common case, cheap (a batch's set-up makes thousands)
            dff = float(feed)
        else:
            d = np.asarray(feed, dtype=np.float64).ravel()
            dff = float(d[0]) if d.shape[0] else 0.0
        return StateSpaceRealization(
            A=np.asarray(A, dtype=np.float64).reshape(B.shape[0], B.shape[0]),
            B=B,
            C=np.asarray(C, dtype=np.float64).ravel(),
            Dff=dff,
            dead_time=float(self.dead_time),
        )

    def to_control(self, *, pade_order: int | None = None) -> control.TransferFunction:
        """Convert to a python-control ``TransferFunction``.

        The dead time is kept as the attribute ``dead_time`` of the returned
        object (python-control has no delay element). Only if `pade_order` is
        given is the delay multiplied in as a Padé approximation.

        Examples
        --------
        >>> from relaytune.plants import FOPDT
        >>> tf = FOPDT(gain=2.0, time_constant=10.0, dead_time=1.0).to_control()
        >>> tf.dead_time
        1.0
        """
        import control

        num, den = self._polynomials()
        sys = control.tf(num.tolist(), den.tolist())
        if pade_order is not None:
            if self.dead_time > 0:
                pn, pd = control.pade(self.dead_time, int(pade_order))
                sys = sys * control.tf(pn, pd)
            sys.dead_time = 0.0
        else:
            sys.dead_time = float(self.dead_time)
        return sys

    def _slowest_time(self) -> float:
        tcs = [t for t in self._time_constants() if t > 0] + [self.dead_time]
        return max(t for t in tcs if t > 0) if any(t > 0 for t in tcs) else 1.0

    def _fastest_time(self) -> float:
        tcs = [t for t in self._time_constants() if t > 0] + [self.dead_time]
        pos = [t for t in tcs if t > 0]
        return min(pos) if pos else 1.0

    def __str__(self) -> str:
        return self.spec


def bracketed_root(f: Callable[[float], float], a: float, fa: float, b: float, fb: float) -> float:
    """The root of `f` in ``[a, b]`` (``fa``, ``fb`` of opposite signs) to double precision.

    Regula falsi with the Illinois step, bisecting when it stalls: what ``brentq``
    does for a smooth bracketed function, without importing scipy.optimize (half a
    second) into every command that asks a plant for its ultimate point.

    Examples
    --------
    >>> round(bracketed_root(lambda x: x * x - 2.0, 1.0, -1.0, 2.0, 2.0), 15)
    1.414213562373095
    """
    side = 0
    for _ in range(200):
        if fa == 0.0:
            return a
        if fb == 0.0 or abs(b - a) <= 1e-14 * abs(b) + 1e-300:
            return b
        c = b - fb * (b - a) / (fb - fa)
        if not a < c < b and not b < c < a:
            c = 0.5 * (a + b)
        fc = f(c)
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return b
