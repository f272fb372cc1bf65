"""From a relay (and PID) to the engine's parameter arrays, and single runs through the engine.

The one place where relay-layer objects become engine arguments: single runs in
memory (:func:`run_single`), streamed runs (:mod:`relaytune.relay.stream`) and the
closed-loop simulator (:mod:`relaytune.relay.step`) all build their runs here, so
they compute the same numbers.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from relaytune._engine.layout import N_STEPS
from relaytune.exceptions import InvalidParameterError
from relaytune.plants._discretize import Discretization
from relaytune.relay.elements import Relay
from relaytune.relay.pid import PID

if TYPE_CHECKING:
    from relaytune._engine import runs

__all__ = ["limits", "new_run", "run_single", "uses_relay_loop"]


def limits(relay: Relay | None, pid: PID | None) -> tuple[float, float]:
    """The plant-input limits that the relay and the PID impose together."""
    lo, hi = -np.inf, np.inf
    for lim in (relay.output_limits if relay else None, pid.output_limits if pid else None):
        if lim is not None:
            lo, hi = max(lo, lim[0]), min(hi, lim[1])
    if not lo < hi:
        raise InvalidParameterError(
            f"the relay and PID output limits do not overlap: combined ({lo}, {hi})."
        )
    return lo, hi


def uses_relay_loop(relay: Relay | None, pid: PID | None, sp_step: object, load: object,
                    dff: float, ext_u: object = None) -> bool:
    """Whether an experiment runs on the relay-only loop (faster; the same numbers)."""
    return (relay is not None and pid is None and sp_step is None and load is None
            and ext_u is None and dff == 0.0)


def new_run(
    disc: Discretization, n_steps: int, relay: Relay | None, pid: PID | None, u0: float,
    y0: float, setpoint: float, sp_step: tuple[float, float] | None,
    load: tuple[float, float] | None, quantization: float, max_switches: int, *,
    ext_u: NDArray[np.float64] | None = None, force_general: bool = False,
) -> runs.Run:
    """An engine run of one experiment, not started (see `relaytune._engine.runs.Run`).

    `force_general` runs a relay-only experiment on the general loop (to compare the two).
    """
    umin, umax = limits(relay, pid)
    general = force_general or not uses_relay_loop(relay, pid, sp_step, load, disc.Dff, ext_u)
    r_step_k = n_steps + 1
    r_step = 0.0
    if sp_step is not None:
        q = sp_step[0] / disc.dt - 1e-9
        r_step_k = int(math.ceil(q)) if q < n_steps + 1 else n_steps + 1
        r_step = sp_step[1]
    rel = relay
    from relaytune._engine import runs  # numba only once a kernel runs

    ipar, fpar = runs.loop_params(
        m=disc.m, f=disc.f, dt=disc.dt, norm_a=disc.norm_a, n_steps=n_steps, dff=disc.Dff,
        relay_on=rel is not None, exact=rel is not None and rel.switching == "exact",
        high=rel.high if rel else 0.0, low=rel.low if rel else 0.0,
        eps=rel.hysteresis if rel else 0.0, init_high=setpoint - y0 >= 0.0,
        pid_on=pid is not None, kp=pid.kp if pid else 0.0, ki=pid.ki if pid else 0.0,
        kd=pid.kd if pid else 0.0, tf=pid.tf if pid else 0.0,
        bw=pid.setpoint_weight if pid else 1.0, cw=pid.derivative_weight if pid else 0.0,
        tt=pid.effective_tracking_time if pid else 0.0, umin=umin, umax=umax, u0=u0, y0=y0,
        r0=setpoint, r_step_k=r_step_k, r_step=r_step, quant=quantization,
    )
    mats = runs.as_mats((disc.A, disc.B, disc.C, disc.Phi, disc.G1, disc.G2))
    ext = None
    if general:
        empty = np.zeros(0)
        ext = (empty if ext_u is None else np.ascontiguousarray(ext_u, dtype=np.float64),
               np.array([load[0]]) if load is not None else empty,
               np.array([load[1]]) if load is not None else empty)
    return runs.Run(mats, ipar, fpar, general=general, max_switches=max_switches, ext=ext)


def run_single(
    disc: Discretization, n_steps: int, relay: Relay | None, pid: PID | None, u0: float,
    y0: float, setpoint: float, sp_step: tuple[float, float] | None,
    load: tuple[float, float] | None, noise: NDArray[np.float64], quantization: float,
    max_switches: int, *, ext_u: NDArray[np.float64] | None = None,
    force_general: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
           NDArray[np.float64], int, int, bool]:
    """One whole experiment in memory: ``(y, y_true, u, switch_times, status, n_switches,
    high_at_end)``."""
    run = new_run(disc, n_steps, relay, pid, u0, y0, setpoint, sp_step, load, quantization,
                  max_switches, ext_u=ext_u, force_general=force_general)
    n = int(run.ipar[N_STEPS])
    y = np.empty(n)
    y_true = np.empty(n)
    u = np.empty(n)
    run.advance(n, noise=noise, sig=(y, y_true, u))
    return y, y_true, u, run.switch_times(), run.status, run.n_switches, run.high
