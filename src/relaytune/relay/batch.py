"""Many relay experiments in one call (datasets, sweeps, Monte-Carlo noise studies)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._engine import layout as slots
from relaytune._validation import check_int, check_rng
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.plants._discretize import discretize_stack
from relaytune.relay._runner import limits, run_single
from relaytune.relay.elements import Relay
from relaytune.relay.experiment import (
    RelayExperiment,
    _Job,
    assemble_experiment,
    prepare_job,
    time_setpoint,
)

__all__ = ["group_jobs", "kernel_inputs", "prepare_jobs", "simulate_relay_batch"]

#: bytes of kernel output (y, y_true, u) held at once per chunk when results are reduced
CHUNK_BYTES = 256 * 2**20


def _per_experiment(name: str, value: Any, n: int) -> list[Any]:
    """Broadcast a scalar (or None) to `n` experiments, or check a sequence's length."""
    if value is None or isinstance(value, (int, float, np.integer, np.floating, Relay)):
        return [value] * n
    values = list(value)
    if len(values) != n:
        raise InvalidParameterError(
            f"`{name}` must be one value or one per plant ({n}); got {len(values)} values."
        )
    return values


def _seeds(rng: Any, n: int) -> list[Any]:
    if isinstance(rng, np.random.Generator):
        # a Generator cannot be split reproducibly by callers; derive child seeds from it
        return list(np.random.SeedSequence(int(rng.integers(2**63))).spawn(n))
    if isinstance(rng, np.random.SeedSequence):
        return list(rng.spawn(n))
    return list(np.random.SeedSequence(rng).spawn(n))


def prepare_jobs(
    plants: Sequence[Plant],
    relays: Relay | Sequence[Relay] | None,
    *,
    dt: Any,
    duration: Any,
    noise_std: Any,
    noise_correlation_time: float,
    quantization: Any,
    setpoint: float,
    rng: Any,
    max_switches: int | None,
) -> list[_Job]:
    """Validate a batch request: one job per plant, seeds spawned from `rng`."""
    plants = list(plants)
    n = len(plants)
    if n == 0:
        return []
    relay_list = _per_experiment("relays", relays, n)
    dts = _per_experiment("dt", dt, n)
    durs = _per_experiment("duration", duration, n)
    noises = _per_experiment("noise_std", noise_std, n)
    quants = _per_experiment("quantization", quantization, n)
    if max_switches is not None:
        max_switches = check_int("max_switches", max_switches, minimum=0)
    check_rng(rng)
    noisy = any(v is None or v != 0 for v in noises)
    # a noise-free experiment draws nothing: its seed would change nothing, so none is spawned
    if noisy:
        seeds = _seeds(rng, n)
    else:
        seeds = [None] * n
        if isinstance(rng, np.random.Generator):
            rng.integers(2**63)  # advance the caller's generator as a noisy batch would
    jobs = []
    templates: dict[tuple[Any, ...], dict[str, Any]] = {}
    default_relay = Relay()  # one object, so experiments without a relay share a template
    for i in range(n):
        relay = relay_list[i] if relay_list[i] is not None else default_relay
        key = (id(relay), dts[i], durs[i], noises[i], quants[i])
        tmpl = templates.get(key) if dts[i] is not None and durs[i] is not None else None
        if tmpl is not None and isinstance(plants[i], Plant):
            # same settings as an earlier experiment, already validated: only the plant
            # differs (the constructor from the template's fields; `dataclasses.replace`
            # costs 15 us a call, half the set-up of a batch experiment)
            jobs.append(_Job(**tmpl, plant=plants[i], ss=plants[i].state_space(), rng=seeds[i]))
            continue
        job = prepare_job(plants[i], relay, dt=dts[i], duration=durs[i], noise_std=noises[i],
                          noise_correlation_time=noise_correlation_time,
                          quantization=quants[i], setpoint=setpoint, rng=seeds[i],
                          max_switches=max_switches, check_resolved=False)
        templates[key] = {f.name: getattr(job, f.name) for f in fields(job)
                          if f.name not in _PER_PLANT}
        jobs.append(job)
    return jobs


#: the fields of a job that differ between experiments sharing their settings
_PER_PLANT = frozenset({"plant", "ss", "rng"})


def simulate_relay_batch(
    plants: Sequence[Plant],
    relays: Relay | Sequence[Relay] | None = None,
    *,
    dt: float | Sequence[float] | None = None,
    duration: float | Sequence[float] | None = None,
    noise_std: float | Sequence[float] = 0.0,
    noise_correlation_time: float = 0.0,
    quantization: float | Sequence[float] = 0.0,
    setpoint: float = 0.0,
    rng: None | int | np.random.Generator | np.random.SeedSequence = None,
    reduce: Callable[[RelayExperiment], Any] | None = None,
    max_switches: int | None = None,
    progress: Callable[[int], Any] | None = None,
) -> list[Any]:
    """Simulate many offline relay experiments; equal to one-by-one runs, much faster.

    Experiment ``i`` is exactly ``simulate_relay_experiment(plants[i], relays[i],
    dt=dt[i], duration=duration[i], noise_std=noise_std[i], ..., rng=seeds[i])``
    where ``seeds = SeedSequence(rng).spawn(len(plants))``. Experiments of one
    state dimension and length are advanced side by side in a vectorised,
    multi-threaded kernel (numba threads; set ``NUMBA_NUM_THREADS`` to limit them).

    Parameters
    ----------
    plants : sequence of Plant (or of anything :func:`simulate_relay_experiment` takes)
        Any plants; those sharing a state dimension and record length are grouped.
    relays : Relay or sequence of Relay, optional
        One relay for all, or one per plant (default: ideal, height 1).
    dt, duration : float or sequence, optional
        Sample interval and record length in seconds (default: per plant, as in
        :func:`simulate_relay_experiment`).
    noise_std, quantization : float or sequence
        Measurement noise std and sensor quantisation step (output units).
    noise_correlation_time : float
        0 for white noise, else the correlation time of coloured noise (s).
    setpoint : float
        Setpoint (output units).
    rng : None, int, SeedSequence or Generator
        Root of the per-experiment seeds.
    reduce : callable, optional
        Applied to each experiment as soon as it is simulated; its results are
        returned instead of the experiments, and the signals are released
        (memory stays bounded for large batches).
    max_switches : int, optional
        Switching instants stored per experiment.
    progress : callable, optional
        Called with the number of experiments just finished (e.g. ``tqdm.update``).

    Returns
    -------
    list
        One :class:`RelayExperiment` (or `reduce` result) per plant, in order.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_batch
    >>> plants = [FOPDT(1.0, t1, 1.0) for t1 in (0.5, 2.0, 8.0)]
    >>> periods = simulate_relay_batch(plants, Relay(), dt=0.01, duration=60.0,
    ...                                reduce=lambda e: e.switch_times[-1] - e.switch_times[-3])
    >>> [round(float(p), 3) for p in periods]   # exact: 2 T1 ln(2 e^{D/T1} - 1)
    [2.623, 3.327, 3.778]
    """
    jobs = prepare_jobs(plants, relays, dt=dt, duration=duration, noise_std=noise_std,
                        noise_correlation_time=noise_correlation_time, quantization=quantization,
                        setpoint=setpoint, rng=rng, max_switches=max_switches)
    n = len(jobs)
    results: list[Any] = [None] * n
    for key, idx in group_jobs(jobs).items():
        if key[0] < 0:
            for i in idx:
                results[i] = _finish(_single(jobs[i]), reduce)
                if progress is not None:
                    progress(1)
            continue
        from relaytune._engine import runs  # numba only once a kernel runs

        n_steps = key[1]
        # kernel calls of bounded work (Ctrl-C is honoured between them) and, when the
        # results are reduced, of bounded memory
        per_chunk = runs.batch_size(key[0], n_steps)
        if reduce:
            per_chunk = min(per_chunk, max(8, CHUNK_BYTES // (24 * n_steps)))
        for c0 in range(0, len(idx), per_chunk):
            chunk = idx[c0: c0 + per_chunk]
            exps = _run_group([jobs[i] for i in chunk], exact=key[2])
            for i, e in zip(chunk, exps, strict=True):
                results[i] = _finish(e, reduce)
            if progress is not None:
                progress(len(chunk))
    return results


def _finish(exp: RelayExperiment, reduce: Callable[[RelayExperiment], Any] | None) -> Any:
    return exp if reduce is None else reduce(exp)


def _single(job: _Job) -> RelayExperiment:
    from relaytune.plants._discretize import discretize

    disc = discretize(job.ss, job.dt)
    out = run_single(disc, job.n_steps, job.relay, None, job.u0, job.y0, job.setpoint, None,
                     None, job.noise(), job.quantization, job.max_switches)
    return assemble_experiment(job, *out[:6])


def kernel_inputs(jobs: list[_Job]) -> tuple[Any, ...]:
    """``(mats, ipar, fpar, noise)`` of the batch kernel for jobs of one dimension and length."""
    N = len(jobs)
    n_steps = jobs[0].n_steps
    st = discretize_stack([j.ss for j in jobs], np.array([j.dt for j in jobs]))
    mats = (st["A"], st["B"], st["C"], st["Phi"], st["G1"], st["G2"])
    relays = [j.relay for j in jobs]
    assert all(r is not None for r in relays)
    lims = np.array([limits(r, None) for r in relays])
    u0 = np.array([j.u0 for j in jobs])
    y0 = np.array([j.y0 for j in jobs])
    r0 = np.array([j.setpoint for j in jobs])
    from relaytune._engine import runs

    ipar, fpar = runs.loop_params(
        m=st["m"], f=st["f"], dt=st["dt"], norm_a=st["norm_a"], n_steps=n_steps, relay_on=True,
        exact=np.array([r.switching == "exact" for r in relays]),  # type: ignore[union-attr]
        high=np.array([r.high for r in relays]),  # type: ignore[union-attr]
        low=np.array([r.low for r in relays]),  # type: ignore[union-attr]
        eps=np.array([r.hysteresis for r in relays]),  # type: ignore[union-attr]
        init_high=r0 - y0 >= 0.0, umin=lims[:, 0], umax=lims[:, 1], u0=u0, y0=y0, r0=r0,
        quant=np.array([j.quantization for j in jobs]), count=N)
    noises = [j.noise() for j in jobs]
    if any(z.size for z in noises):
        noise = np.zeros((N, n_steps))
        for i, z in enumerate(noises):
            if z.size:
                noise[i] = z
    else:
        noise = np.zeros((N, 0))
    return mats, ipar, fpar, noise


def group_jobs(jobs: list[_Job]) -> dict[tuple[int, int, bool], list[int]]:
    """Indices of jobs the parallel relay kernel can run together; key ``(-1, i, False)``: alone."""
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for i, job in enumerate(jobs):
        ss = job.ss
        fits = (ss.Dff == 0.0 and job.relay is not None and job.pid is None
                and job.load is None and job.setpoint_step is None)
        key = ((ss.A.shape[0], job.n_steps, job.relay.switching == "exact")  # type: ignore[union-attr]
               if fits else (-1, i, False))
        groups.setdefault(key, []).append(i)
    return groups


def _run_group(jobs: list[_Job], *, exact: bool) -> list[RelayExperiment]:
    """Run experiments of one state dimension and length in the parallel relay kernel."""
    mats, ipar, fpar, noise = kernel_inputs(jobs)
    N, n_steps = len(jobs), jobs[0].n_steps
    max_sw = max(j.max_switches for j in jobs)
    y = np.empty((N, n_steps))
    y_true = np.empty((N, n_steps))
    u = np.empty((N, n_steps))
    sw = np.empty((N, max_sw))
    none = np.zeros((N, 0))
    from relaytune._engine import runs

    ist = runs.run_batch(mats, ipar, fpar, noise=noise, sig=(y, y_true, u), sw=(sw, none, none))
    status, nsw = ist[:, slots.STATUS], ist[:, slots.N_SW]
    shared_t: dict[float, NDArray[np.float64]] = {}
    shared_r: dict[tuple[float, float], NDArray[np.float64]] = {}
    out = []
    for i, job in enumerate(jobs):
        t = shared_t.get(job.dt)
        if t is None:
            t = shared_t[job.dt] = np.arange(n_steps, dtype=np.float64) * job.dt
        r = shared_r.get((job.dt, job.setpoint))
        if r is None:
            r = shared_r[(job.dt, job.setpoint)] = time_setpoint(t, job.setpoint, None, job.dt)
        k = min(int(nsw[i]), job.max_switches)
        out.append(assemble_experiment(job, y[i], y_true[i], u[i], sw[i, :k].copy(),
                                       int(status[i]), int(nsw[i]), t=t, r=r))
    return out
