"""The compiled simulation kernels: which a call needs, whether they are cached, compiling ahead.

relaytune's simulation loops are compiled by numba on their first use and kept in
numba's on-disk cache, so compiling happens once per install (and again after an
upgrade). Only the kernels a call needs are compiled: a relay experiment on a
first-order plant compiles far less than a sweep over eight-lag circuits.

* :func:`simulation_kernels` names the kernels a simulation will use;
* :func:`kernel_status` says which of them are not compiled yet and about how long
  compiling them takes, so a program can tell its user before it goes quiet;
* :func:`compile_kernels` compiles them ahead (``relaytune warmup``).

Examples
--------
>>> from relaytune.plants import FOPDT
>>> from relaytune.relay import Relay, kernel_status, simulation_kernels
>>> simulation_kernels(FOPDT(1.0, 10.0, 1.0), Relay())
('zoh-1', 'relay-1-signals')
>>> status = kernel_status(simulation_kernels(FOPDT(1.0, 10.0, 1.0), Relay()))
>>> status.compile_seconds >= 0.0 and isinstance(status.cold, tuple)
True
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from relaytune._engine import catalog
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant, as_plant
from relaytune.relay._runner import uses_relay_loop
from relaytune.relay.elements import Relay
from relaytune.relay.pid import PID

__all__ = ["KERNELS", "KERNEL_SECONDS", "CompiledKernels", "KernelStatus", "compile_kernels",
           "kernel_status", "simulation_kernels"]

#: every kernel variant, with what it serves
KERNELS: dict[str, str] = dict(catalog.WHAT)
#: each kernel's cold compile time (s) on a 2-core machine, compiled alone (estimates)
KERNEL_SECONDS: dict[str, float] = dict(catalog.SECONDS)


@dataclass(frozen=True, slots=True)
class KernelStatus:
    """Which of some kernels are compiled (in numba's on-disk cache) and which are not.

    Attributes
    ----------
    kernels : tuple of str
        The kernels asked about (names of :data:`KERNELS`).
    cold : tuple of str or None
        Those that their first call will compile; None when numba's cache could not be
        inspected (a numba release whose cache layout differs): unknown.
    compile_seconds : float
        Estimated seconds compiling `cold` takes on a 2-core machine (0 when nothing is
        cold or when unknown).
    """

    kernels: tuple[str, ...]
    cold: tuple[str, ...] | None
    compile_seconds: float

    @property
    def cached(self) -> bool:
        """Every kernel is compiled already (False when unknown)."""
        return self.cold is not None and not self.cold


@dataclass(frozen=True, slots=True)
class CompiledKernels:
    """What :func:`compile_kernels` did.

    Attributes
    ----------
    kernels : tuple of str
        The kernels, in the order compiled (or loaded from the cache).
    seconds : tuple of float
        Wall-clock seconds each took.
    """

    kernels: tuple[str, ...]
    seconds: tuple[float, ...]

    @property
    def total_seconds(self) -> float:
        """Seconds for all of them."""
        return float(sum(self.seconds))


def simulation_kernels(
    plant: Plant, relay: Relay | None = None, *, pid: PID | None = None,
    load_disturbance: tuple[float, float] | None = None,
    setpoint_step: tuple[float, float] | None = None, signals: bool = True,
) -> tuple[str, ...]:
    """The kernels a simulation of `plant` will use (names of :data:`KERNELS`).

    Parameters
    ----------
    plant : Plant, str or control.TransferFunction
    relay, pid, load_disturbance, setpoint_step
        As given to :func:`~relaytune.relay.simulate_relay_experiment` (or
        :func:`~relaytune.relay.stream_relay_experiment`).
    signals : bool
        Whether the signals are kept (False: the limit cycle only, as
        :func:`~relaytune.relay.simulate_limit_cycles` does; a batch keeping its signals,
        :func:`~relaytune.relay.simulate_relay_batch`, runs the single run's kernel).
    """
    ss = as_plant(plant).state_space()
    order = "1" if ss.A.shape[0] == 1 else "n"
    names = [f"zoh-{order}"]
    if relay is None and pid is None:
        relay = Relay()
    relay_only = uses_relay_loop(relay, pid, setpoint_step, load_disturbance, ss.Dff)
    if not relay_only:
        names.append(f"loop-{order}")
    elif signals:
        names.append(f"relay-{order}-signals")
    else:
        # first-order sweeps go four at a time unless noise or a sampled relay keeps them apart
        names += ["lanes", "relay-1"] if order == "1" else ["relay-n"]
    return tuple(names)


def _check_names(kernels: Sequence[str] | None) -> tuple[str, ...]:
    if kernels is None:
        return tuple(KERNELS)
    names = tuple(kernels)
    unknown = [k for k in names if k not in KERNELS]
    if unknown:
        raise InvalidParameterError(
            f"unknown kernel(s) {', '.join(map(repr, unknown))}; known: {', '.join(KERNELS)}.")
    return names


def kernel_status(kernels: Sequence[str] | None = None) -> KernelStatus:
    """Whether `kernels` (default: all) are compiled, and how long compiling the rest takes.

    Nothing is compiled: the answer comes from numba's on-disk cache index.
    """
    from relaytune._engine import kernels as variants  # numba: reads its cache index

    names = _check_names(kernels)
    cold = variants.cold(names)
    return KernelStatus(kernels=names, cold=cold,
                        compile_seconds=catalog.estimate(cold) if cold else 0.0)


def compile_kernels(kernels: Sequence[str] | None = None, *,
                    progress: Callable[[str, int, int], Any] | None = None,
                    clock: Callable[[], float] = time.perf_counter) -> CompiledKernels:
    """Compile `kernels` (default: all) now, so that later calls start at once.

    Each is compiled once per install and kept in numba's on-disk cache; a kernel
    already cached only loads (a fraction of a second).

    Parameters
    ----------
    kernels : sequence of str, optional
        Names of :data:`KERNELS`.
    progress : callable, optional
        Called as ``progress(name, index, count)`` before each kernel.
    clock : callable
        Monotonic clock in seconds (for the timings).
    """
    from relaytune._engine import kernels as variants

    names = _check_names(kernels)
    seconds = []
    for i, name in enumerate(names):
        if progress is not None:
            progress(name, i, len(names))
        seconds.append(variants.compile_variant(name, clock=clock))
    return CompiledKernels(kernels=names, seconds=tuple(seconds))
