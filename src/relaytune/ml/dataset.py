"""Training data: simulated relay experiments over plant families, with reference labels.

Every row is one relay experiment: the plant spec, the relay, the
non-idealities (noise, sampling, switching), the features of its limit cycle
(:mod:`relaytune.ml.features`) and the targets, the plant's reference FOPDT and
double-pole SOPDT (:func:`relaytune.ml.reference.reference_targets`). Several
experiments share a plant (column ``plant_id``), so cross-validation can be
grouped by plant.

Randomness: the plants, relays and settings are drawn in the calling process
from `rng`; each experiment gets its own integer seed (column ``seed``) for its
noise. The rows therefore do not depend on how the work is split, locally or on
a dask cluster.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd

from relaytune._validation import as_rng, check_int
from relaytune.exceptions import DataWarning, InvalidParameterError, RelayTuneError
from relaytune.ml.features import experiment_features
from relaytune.ml.reference import reference_targets
from relaytune.plants import FOPDT, SOPDT, HigherOrderPDT, LagCascade, Plant, ReferenceCircuit
from relaytune.relay import Relay, simulate_relay_experiment

__all__ = [
    "FAMILIES",
    "MAX_EXPERIMENTS",
    "TARGET_NAMES",
    "estimate_seconds",
    "format_duration",
    "generate_dataset",
    "generate_spice_dataset",
    "read_measured_table",
    "sample_plant",
]

#: plant families a dataset can draw from
FAMILIES = ("fopdt", "sopdt", "lags", "circuit", "zeros")
#: label columns
TARGET_NAMES = ("fopdt_T1", "fopdt_D", "sopdt_T1", "sopdt_D")
#: number of experiments per plant (different relays and non-idealities)
EXPERIMENTS_PER_PLANT = 8
#: whole periods simulated per experiment and samples per period range
PERIODS = 16
SAMPLES_PER_PERIOD = (200, 400)
#: rows handed to one worker task
CHUNK_PLANTS = 100
#: most experiments one call generates: about 3.5 h on one core (SECONDS_PER_EXPERIMENT) and
#: ~1 GB of rows; larger sets are built from several runs with different seeds
MAX_EXPERIMENTS = 1_000_000
#: most ngspice runs one call makes (about a second each)
MAX_SPICE_RUNS = 20_000
#: measured cost of one simulated experiment on one core (2-core development machine, 2026)
SECONDS_PER_EXPERIMENT = 0.013


@dataclass(frozen=True, slots=True)
class _Task:
    """One plant and the raw random draws of its experiments (turned into settings in the worker)."""

    plant_id: int
    family: str
    plant: Plant
    draws: np.ndarray  # (experiments, 10) uniforms and a seed, see _settings


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def sample_plant(family: str, rng: np.random.Generator) -> Plant:
    """Draw one plant of `family` (see :data:`FAMILIES`).

    Time scales span 0.05-20 s (log-uniform), dead-time ratios 0.02-5, gains
    0.5-2. ``circuit`` is the reference hardware's eight buffered RC stages with
    every R and C drawn from E6 values around 10 kOhm / 10 uF (Section 5.1.1
    varies the components). ``zeros`` are third-to-fifth order lags with a
    left- or right-half-plane zero.

    Examples
    --------
    >>> import numpy as np
    >>> sample_plant("fopdt", np.random.default_rng(0)).kind
    'fopdt'
    """
    if family not in FAMILIES:
        raise InvalidParameterError(f"`family` must be one of {FAMILIES}; got {family!r}.")
    tau = _log_uniform(rng, 0.05, 20.0)
    k = _log_uniform(rng, 0.5, 2.0)
    if family == "fopdt":
        return FOPDT(gain=k, time_constant=tau, dead_time=tau * _log_uniform(rng, 0.02, 5.0))
    if family == "sopdt":
        t2 = tau * rng.uniform(0.05, 1.0)
        return SOPDT(
            gain=k,
            time_constant=tau,
            dead_time=tau * _log_uniform(rng, 0.02, 5.0),
            time_constant2=t2,
        )
    if family == "lags":
        n = int(rng.integers(3, 9))  # >= 3 lags: a phase crossover even without dead time
        taus = tuple(sorted((tau * _log_uniform(rng, 0.01, 1.0) for _ in range(n)), reverse=True))
        d = 0.0 if rng.random() < 0.3 else tau * _log_uniform(rng, 0.01, 2.0)
        return LagCascade(gain=k, time_constants=taus, dead_time=d)
    if family == "circuit":
        e6 = np.array([1.0, 1.5, 2.2, 3.3, 4.7, 6.8])
        r = tuple(float(rng.choice(e6) * 10 ** rng.integers(3, 5)) for _ in range(8))
        c = tuple(float(rng.choice(e6) * 10.0 ** rng.integers(-6, -4)) for _ in range(8))
        return ReferenceCircuit(resistances=r, capacitances=c)
    n = int(rng.integers(3, 6))
    t0 = tau * rng.uniform(-2.0, 0.5)
    return HigherOrderPDT(
        gain=k,
        time_constant=tau,
        order=n,
        zero_time=t0,
        dead_time=tau * _log_uniform(rng, 0.02, 1.0),
    )


def _draw_tasks(
    n_plants: int, families: Sequence[str], rng: np.random.Generator, per_plant: int
) -> list[_Task]:
    # only random draws here: the ultimate point each setting depends on is computed in the workers
    tasks = []
    for pid in range(n_plants):
        family = families[int(rng.integers(len(families)))]
        plant = sample_plant(family, rng)
        draws = rng.random((per_plant, 10))
        draws[:, 9] = rng.integers(2**31 - 1, size=per_plant)
        tasks.append(_Task(pid, family, plant, draws))
    return tasks


def _settings(draws: np.ndarray, ku: float, pu: float) -> tuple[Relay, float, float, float, int]:
    """Relay, dt, duration, noise and seed of one experiment from its draws and the plant's ultimate point."""
    h = 6.0 + 6.0 * draws[0]
    a_est = 4.0 * h / (math.pi * ku)  # DF amplitude of the ideal relay
    eps = 0.3 * draws[2] * a_est if draws[1] < 0.4 else 0.0
    bias = (-0.15 + 0.3 * draws[4]) * h if draws[3] < 0.3 else 0.0
    switching: Literal["exact", "sample"] = "sample" if draws[5] < 0.25 else "exact"
    relay = Relay(amplitude=h, hysteresis=eps, bias=bias, switching=switching)
    stretch = 1.0 + 3.0 * eps / a_est + 2.0 * abs(bias) / h  # hysteresis and bias slow the cycle
    lo, hi = SAMPLES_PER_PERIOD
    dt = pu / (lo + (hi - lo) * draws[6])
    noise = 0.03 * draws[8] * a_est if draws[7] < 0.5 else 0.0
    return relay, float(dt), float(PERIODS * pu * stretch), float(noise), int(draws[9])


def _measure(rec: Any) -> Any:
    """The experiment measured as ``identify`` measures it (one segmentation for train and serve)."""
    from relaytune.identification.experiment import measure_experiment

    with warnings.catch_warnings():
        # a loosened settling test is said to the user by identify; a row only needs the cycle
        warnings.simplefilter("ignore")
        return measure_experiment(rec)


def _run_tasks(tasks: Sequence[_Task]) -> pd.DataFrame:
    """Simulate, summarise and label a chunk of plants (runs in a worker): one frame of rows."""
    from threadpoolctl import threadpool_limits

    # many tiny matrix exponentials: threaded BLAS only adds contention between workers
    with threadpool_limits(1):
        # a frame, not row dicts: a million dicts would take ~5 GB in the parent
        return pd.DataFrame(_run_tasks_serial(tasks))


def _run_tasks_serial(tasks: Sequence[_Task]) -> list[dict[str, Any]]:
    rows = []
    for task in tasks:
        try:
            ku, pu = task.plant.ultimate_point()
            targets = reference_targets(task.plant, w180=2.0 * math.pi / pu)
        except RelayTuneError:
            continue
        for draws in task.draws:
            relay, dt, duration, noise, seed = _settings(draws, ku, pu)
            try:
                exp = simulate_relay_experiment(
                    task.plant, relay, dt=dt, duration=duration, noise_std=noise, rng=seed
                )
                measured = _measure(exp.to_recording())
                feats = experiment_features(measured, gain=targets["K"])
            except RelayTuneError:
                continue
            row: dict[str, Any] = {
                "plant_id": task.plant_id,
                "family": task.family,
                "plant": task.plant.spec,
                "relay_height": relay.amplitude,
                "relay_hysteresis": relay.hysteresis,
                "relay_bias": relay.bias,
                "switching": relay.switching,
                "dt": dt,
                "duration": duration,
                "noise_std": noise,
                "seed": seed,
                "cycles": measured.cycle.cycles_used,
            }
            row.update(feats)
            row.update(targets)
            rows.append(row)
    return rows


def _chunks(tasks: list[_Task], size: int) -> list[list[_Task]]:
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def format_duration(seconds: float) -> str:
    """A duration for people: seconds, minutes, hours, days or years.

    Examples
    --------
    >>> format_duration(45), format_duration(12600), format_duration(6.5e11)
    ('45 s', '3.5 h', '2.06e+04 years')
    """
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    if seconds < 2 * 365 * 86400:
        return f"{seconds / 86400:.0f} days"
    return f"{seconds / (365 * 86400):.3g} years"


def estimate_seconds(n: int, n_jobs: int = 1) -> float:
    """Rough wall time of :func:`generate_dataset` for `n` experiments on `n_jobs` local workers.

    Examples
    --------
    >>> round(estimate_seconds(10_000, 2))
    65
    """
    return n * SECONDS_PER_EXPERIMENT / max(1, n_jobs)


def _check_size(n: Any, limit: int, what: str, per_item: float, jobs: int) -> int:
    n = check_int("n", n, minimum=1)
    if n > limit:
        raise InvalidParameterError(
            f"`n` (--n) must be at most {limit} {what} (about {format_duration(limit * per_item / jobs)} "
            f"on {jobs} worker{'s' if jobs > 1 else ''}); got {n} (about "
            f"{format_duration(n * per_item / jobs)}). Generate a larger set in several runs with "
            "different seeds (--seed) and concatenate them."
        )
    return n


def generate_dataset(
    n: int,
    *,
    families: Sequence[str] = FAMILIES,
    rng: None | int | np.random.Generator | np.random.SeedSequence = None,
    scheduler: str | None = None,
    n_jobs: int | None = None,
    progress: bool = True,
    experiments_per_plant: int = EXPERIMENTS_PER_PLANT,
) -> pd.DataFrame:
    """Simulate `n` relay experiments and return features, targets and provenance per row.

    Parameters
    ----------
    n : int
        Number of experiments (rows). Experiments that do not reach a settled
        limit cycle are dropped (``df.attrs['dropped']`` counts them).
    families : sequence of str
        Plant families to draw from, equally often (:data:`FAMILIES`).
    rng : seed or Generator
        Randomness of the plants, relays, settings and noise.
    scheduler : str, optional
        Address of a dask.distributed scheduler (``'tcp://host:8786'``); the
        chunks run there instead of on local processes.
    n_jobs : int, optional
        Local worker processes; default all cores. 1 runs in this process.
    progress : bool
        Show a progress bar (tqdm) over chunks.
    experiments_per_plant : int
        Experiments sharing one plant (different relays and non-idealities).

    Returns
    -------
    pandas.DataFrame
        One row per experiment: ``plant_id``, ``family``, ``plant`` (spec),
        relay and non-ideality settings, ``seed``, the features of
        :func:`relaytune.ml.features.extract_features` and the targets
        :data:`TARGET_NAMES` (plus ``K`` and ``w180``).

    Examples
    --------
    >>> df = generate_dataset(8, families=("fopdt",), rng=1, n_jobs=1, progress=False)
    >>> len(df), bool((abs(df.fopdt_exact_T1 / df.fopdt_T1 - 1) < 0.05).all())
    (8, True)
    """
    jobs = n_jobs if n_jobs is not None else (os.cpu_count() or 1)
    jobs = check_int("n_jobs", jobs, minimum=1)
    n = _check_size(n, MAX_EXPERIMENTS, "experiments", SECONDS_PER_EXPERIMENT, jobs)
    per = check_int("experiments_per_plant", experiments_per_plant, minimum=1)
    families = tuple(families)
    if not families or any(f not in FAMILIES for f in families):
        raise InvalidParameterError(
            f"`families` must be a non-empty subset of {FAMILIES}; got {families!r}."
        )
    gen = as_rng(rng)
    n_plants = -(-n // per)
    tasks = _draw_tasks(n_plants, families, gen, per)
    # trim the last plant's experiments so exactly n are attempted
    extra = n_plants * per - n
    if extra:
        last = tasks[-1]
        tasks[-1] = _Task(last.plant_id, last.family, last.plant, last.draws[: per - extra])
    chunks = _chunks(
        tasks, CHUNK_PLANTS if n_plants > 4 * CHUNK_PLANTS else max(1, n_plants // 8 or 1)
    )
    if scheduler is not None:
        results = _run_dask(chunks, scheduler, progress, n)
    else:
        results = _run_local(chunks, jobs, progress, n)
    frames = [r for r in results if len(r)]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["plant_id"])
    dropped = n - len(df)
    df.attrs["dropped"] = dropped
    if dropped:
        warnings.warn(
            f"{dropped} of {n} experiments reached no settled limit cycle and were dropped.",
            DataWarning,
            stacklevel=2,
        )
    return df


def _bar(total: int, progress: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not progress, desc="experiments", unit="exp")


def _worker_init(parent: int) -> None:
    """In each worker: die by SIGTERM, ignore Ctrl-C (the parent handles it), end with the parent."""
    import signal
    import threading
    import time

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "SIGTERM"):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    def watch() -> None:  # the parent killed outright (SIGKILL) cannot end us: notice it
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    if hasattr(os, "getppid"):
        threading.Thread(target=watch, daemon=True, name="relaytune-parent-watch").start()


def _end_workers(pool: Any) -> None:
    """Stop a process pool now: cancel what is queued and terminate the running workers."""
    stop = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    # before 3.14 ProcessPoolExecutor offers no public way to stop a running task; shutdown()
    # drops the table of processes, so take it first
    procs = list((getattr(pool, "_processes", None) or {}).values())
    # the queue's feeder thread may be blocked writing a chunk into the pipe of a worker that
    # is about to die: never wait for it (the interpreter would hang at exit, joining it)
    call_queue = getattr(pool, "_call_queue", None)
    if call_queue is not None:
        call_queue.cancel_join_thread()
    pool.shutdown(wait=False, cancel_futures=True)
    if stop is not None:
        stop()
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():  # pragma: no cover - SIGTERM is not ignored in the workers
            proc.kill()


def _result(future: Any) -> Any:
    """``future.result()``, waking every 0.2 s so that the main thread runs signal handlers.

    A signal may be delivered to any thread; a main thread blocked in a lock wait would
    run Python's handler (KeyboardInterrupt, the CLI's SIGTERM exception) only when the
    chunk finishes, seconds later.
    """
    from concurrent.futures import TimeoutError as FutureTimeout

    while True:
        try:
            return future.result(timeout=0.2)
        except FutureTimeout:
            continue


def _run_local(chunks: list[list[_Task]], jobs: int, progress: bool, n: int,
               ) -> list[pd.DataFrame]:
    bar = _bar(n, progress)
    try:
        if jobs == 1 or len(chunks) == 1:
            out = []
            for c in chunks:
                out.append(_run_tasks(c))
                bar.update(sum(len(t.draws) for t in c))
            return out
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=min(jobs, len(chunks)), initializer=_worker_init,
                                   initargs=(os.getpid(),))
        try:
            futures = [pool.submit(_run_tasks, c) for c in chunks]
            out = []
            for c, fut in zip(chunks, futures, strict=True):  # in order: rows do not depend on timing
                out.append(_result(fut))
                bar.update(sum(len(t.draws) for t in c))
        except BaseException:
            # Ctrl-C, the CLI's SIGTERM or a failure: no worker may outlive this call
            _end_workers(pool)
            raise
        pool.shutdown(wait=True)
        return out
    finally:
        bar.close()


def _run_dask(
    chunks: list[list[_Task]], scheduler: str, progress: bool, n: int
) -> list[pd.DataFrame]:
    try:
        from distributed import Client
    except ImportError as err:  # pragma: no cover - dask is a declared dependency of [ml]
        raise InvalidParameterError(
            "`scheduler` needs dask.distributed; install relaytune[ml] or omit --scheduler."
        ) from err
    from relaytune.exceptions import ExternalToolError

    try:
        client = Client(scheduler, timeout=10, set_as_default=False)
    except OSError as err:
        raise ExternalToolError(
            f"`scheduler` {scheduler!r} cannot be reached ({err}); start a dask scheduler there or omit it."
        ) from err
    bar = _bar(n, progress)
    futures = []
    try:
        futures = client.map(_run_tasks, chunks, pure=False)
        out = []
        for c, fut in zip(chunks, futures, strict=True):  # in submission order, as locally
            out.append(fut.result())
            bar.update(sum(len(t.draws) for t in c))
        return out
    finally:
        bar.close()
        client.cancel(futures)  # an interrupted run leaves no work queued on the cluster
        client.close()


def read_measured_table(path: Any, *, structure: str = "fopdt") -> pd.DataFrame:
    """A measured dataset in the reference's table format (columns H, A_p, T, T_1, D) as training rows.

    Every row is taken as its own plant (the reference varies R and C per run).
    Only the reference's features ``h, A_p, T`` exist for such rows, so models
    trained on them use ``features='thesis'``.

    Examples
    --------
    >>> from relaytune.io.tables import load_thesis_table
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> load_thesis_table("5.1").to_csv(path, index=False)
    >>> read_measured_table(path)[["h", "A_p", "T", "fopdt_T1"]].shape[1]
    4
    """
    from relaytune.io.tables import read_reference_table

    if structure not in ("fopdt", "sopdt"):
        raise InvalidParameterError(f"`structure` must be 'fopdt' or 'sopdt'; got {structure!r}.")
    table = read_reference_table(path)
    return pd.DataFrame(
        {
            "plant_id": np.arange(len(table)),
            "family": "measured",
            "h": table["H"].to_numpy(dtype=float),
            "A_p": table["A_p"].to_numpy(dtype=float),
            "T": table["T"].to_numpy(dtype=float),
            f"{structure}_T1": table["T_1"].to_numpy(dtype=float),
            f"{structure}_D": table["D"].to_numpy(dtype=float),
        }
    )


def generate_spice_dataset(
    n: int,
    *,
    rng: None | int | np.random.Generator | np.random.SeedSequence = None,
    n_jobs: int | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """`n` runs of the reference rig in ngspice, as training rows with reference-model labels.

    The rigs are drawn by :func:`relaytune.spice.sweep_circuits` (Section
    5.1.1: supply 6-12 V, R and C varied), simulated with
    :func:`relaytune.spice.run_spice_batch`, measured with
    :func:`relaytune.signals.limit_cycle.measure_limit_cycle` and labelled with
    :func:`~relaytune.ml.reference.reference_targets` of the circuit's transfer
    function. Needs ngspice; about a second per run.
    """
    from relaytune.spice import find_ngspice, run_spice_batch, sweep_circuits

    jobs = check_int("n_jobs", n_jobs if n_jobs is not None else (os.cpu_count() or 1), minimum=1)
    n = _check_size(n, MAX_SPICE_RUNS, "ngspice runs", 1.0, jobs)
    find_ngspice()  # before drawing anything: a missing ngspice is one clear error
    gen = as_rng(rng)
    params = sweep_circuits(n, rng=gen)
    recs = run_spice_batch(params, n_jobs=n_jobs, progress=progress, rng=gen, on_error="skip")
    from relaytune.plants import parse_plant_spec

    rows = []
    for i, rec in enumerate(recs):  # failed runs are left out, so the plant comes from the metadata
        try:
            plant = parse_plant_spec(str(rec.metadata["plant"]))
            targets = reference_targets(plant)
            feats = experiment_features(_measure(rec), gain=targets["K"])
        except (RelayTuneError, KeyError):
            continue
        row: dict[str, Any] = {"plant_id": i, "family": "spice", "plant": plant.spec}
        row.update(feats)
        row.update(targets)
        rows.append(row)
    if not rows:
        from relaytune.exceptions import ExternalToolError

        raise ExternalToolError(
            f"none of the {n} ngspice runs gave a usable limit cycle; run one with "
            "`relaytune spice --out run.csv` to see why."
        )
    df = pd.DataFrame(rows)
    df.attrs["dropped"] = n - len(df)
    return df
