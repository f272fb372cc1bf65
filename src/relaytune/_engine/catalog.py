"""The engine's compiled variants by name: what each serves and what compiling it costs.

Plain data, importable without numba: a program can name and describe the kernels,
and estimate a first run, before anything is compiled or even loaded.
:mod:`relaytune._engine.kernels` gives each variant its probe calls.

`SECONDS` holds each variant's cold compile time: CPU seconds above numba's set-up,
compiled alone, measured by ``benchmarks/compile.py`` (2 cores, numba 0.68, Python
3.11; ``docs/benchmarks.md ## compile``) and rounded; a machine of other speed scales
them all alike, so they serve as estimates.

Examples
--------
>>> from relaytune._engine import catalog
>>> catalog.estimate(["zoh-1"]) == catalog.STARTUP_SECONDS + catalog.SECONDS["zoh-1"]
True
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["SECONDS", "STARTUP_SECONDS", "WHAT", "estimate"]

#: variant name -> what it serves
WHAT: dict[str, str] = {
    "zoh-1": "discretisation of first-order plants",
    "zoh-n": "discretisation of plants with 2 or more states",
    "relay-1-signals": "a relay experiment on a first-order plant",
    "relay-n-signals": "a relay experiment on a plant with 2 or more states",
    "loop-1": "a PID loop, load steps or a response of a first-order plant",
    "loop-n": "a PID loop, load steps or a response of a plant with 2 or more states",
    "relay-1": "first-order relay experiments that keep their limit cycle, not the signals",
    "relay-n": "limit-cycle runs of plants with 2 or more states (cascades unrolled)",
    "lanes": "limit-cycle sweeps of first-order plants, four experiments at a time",
}

#: cold compile time of each variant (s) on the reference machine, compiled alone
SECONDS: dict[str, float] = {
    "zoh-1": 2.0, "zoh-n": 8.0,
    "relay-1-signals": 11.0, "relay-n-signals": 15.0,
    "relay-1": 10.0, "relay-n": 24.0,
    "loop-1": 8.0, "loop-n": 14.0,
    "lanes": 24.0,
}
#: numba's own set-up before its first compilation in a process (s)
STARTUP_SECONDS = 1.2


def estimate(names: Sequence[str]) -> float:
    """Seconds that compiling `names` (cold) takes on the reference machine."""
    if not names:
        return 0.0
    return STARTUP_SECONDS + sum(SECONDS[n] for n in names)
