"""A relay experiment computed window by window: memory flat whatever the record length.

:func:`stream_relay_experiment` takes the arguments of
:func:`~relaytune.relay.simulate_relay_experiment` and returns an
:class:`ExperimentStream`, whose iteration yields consecutive
:class:`ExperimentChunk` windows of the same samples (bit for bit: the engine
resumes each window exactly where the last one stopped, and the noise is drawn
in the same sequence). A writer can store each window before the next is
computed (:func:`relaytune.io.open_experiment_writer`), so a record of 10 million
samples needs the memory of one window.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._engine.layout import N_STEPS
from relaytune._validation import check_int
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay._runner import new_run
from relaytune.relay.elements import Relay
from relaytune.relay.experiment import (
    ExperimentSettings,
    _Job,
    check_status,
    experiment_metadata,
    prepare_job,
    time_setpoint,
)
from relaytune.relay.pid import PID

__all__ = ["CHUNK_SAMPLES", "ExperimentChunk", "ExperimentStream", "stream_relay_experiment"]

#: default samples per window (five signals of 8 bytes: 2.6 MB a window)
CHUNK_SAMPLES = 1 << 16


@dataclass(frozen=True, slots=True)
class ExperimentChunk:
    """Consecutive samples ``start, start + 1, ...`` of a streamed experiment.

    Attributes
    ----------
    start : int
        Index of the first sample.
    t, u, y, y_true, r : ndarray
        Time (s), plant input, measured output, noise-free output and setpoint, as in
        :class:`~relaytune.relay.RelayExperiment`.
    """

    start: int
    t: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    y_true: NDArray[np.float64]
    r: NDArray[np.float64]

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """The signals by experiment-file column name (``t, u, y, y_true, r``)."""
        return {"t": self.t, "u": self.u, "y": self.y, "y_true": self.y_true, "r": self.r}


class ExperimentStream:
    """A relay experiment whose samples are computed as it is iterated (once).

    Made by :func:`stream_relay_experiment`. After the iteration has ended,
    :attr:`switch_times` and :meth:`metadata` describe the whole experiment.

    Attributes
    ----------
    plant : Plant
    relay : Relay
    pid : PID or None
    settings : ExperimentSettings
    n_samples : int
        Samples the iteration yields in total.
    """

    __slots__ = ("_job", "_run", "_state", "_switches", "chunk_samples", "n_samples", "pid",
                 "plant", "relay", "settings")

    def __init__(self, job: _Job, chunk_samples: int) -> None:
        self._job = job
        disc = discretize(job.ss, job.dt)
        self._run = new_run(disc, job.n_steps, job.relay, job.pid, job.u0, job.y0, job.setpoint,
                            job.setpoint_step, job.load, job.quantization, job.max_switches)
        self.n_samples = int(self._run.ipar[N_STEPS])
        self.chunk_samples = chunk_samples
        self.plant = job.plant
        self.relay = job.recorded_relay()
        self.pid = job.pid
        self.settings: ExperimentSettings = job.settings((self.n_samples - 1) * job.dt)
        self._state = "new"
        self._switches: NDArray[np.float64] | None = None

    def __iter__(self) -> Iterator[ExperimentChunk]:
        if self._state != "new":
            raise InvalidParameterError("an ExperimentStream can be iterated only once; "
                                        "call stream_relay_experiment again for a new one.")
        self._state = "running"
        return self._chunks()

    def _chunks(self) -> Iterator[ExperimentChunk]:
        job, run, n = self._job, self._run, self.n_samples
        noise = _NoiseWindows(job, n)
        for k0 in range(0, n, self.chunk_samples):
            k1 = min(n, k0 + self.chunk_samples)
            y, y_true, u = np.empty(k1 - k0), np.empty(k1 - k0), np.empty(k1 - k0)
            run.advance(k1, noise=noise.window(k0, k1), sig=(y, y_true, u), base=k0)
            check_status(job, run.status, run.n_switches)
            t = np.arange(k0, k1, dtype=np.float64) * job.dt
            r = time_setpoint(t, job.setpoint, job.setpoint_step, job.dt)
            for arr in (t, u, y, y_true, r):
                arr.setflags(write=False)
            yield ExperimentChunk(start=k0, t=t, u=u, y=y, y_true=y_true, r=r)
        self._switches = run.switch_times()
        self._switches.setflags(write=False)
        self._state = "done"

    @property
    def done(self) -> bool:
        """The iteration has yielded every sample."""
        return self._state == "done"

    @property
    def switch_times(self) -> NDArray[np.float64]:
        """Relay switching instants in seconds (after the iteration)."""
        if self._switches is None:
            raise InvalidParameterError("the switching instants are known once the stream has "
                                        "been iterated to its end.")
        return self._switches

    @property
    def switches_truncated(self) -> bool:
        """More switches occurred than were stored (`max_switches`)."""
        return self._run.n_switches > self._job.max_switches

    def metadata(self) -> dict[str, Any]:
        """JSON-ready provenance, as :meth:`RelayExperiment.metadata` (after the iteration)."""
        return experiment_metadata(self.plant, self.relay, self.pid, self.settings,
                                   int(self.switch_times.size))


class _NoiseWindows:
    """Noise samples ``k0 .. k1`` (inclusive: the loop reads one ahead) in sequence."""

    __slots__ = ("_buf", "_n", "_source", "_start")

    def __init__(self, job: _Job, n: int) -> None:
        self._source = job.noise_source() if job.noise_std != 0.0 else None
        self._n = n
        self._buf = np.zeros(0)
        self._start = 0

    def window(self, k0: int, k1: int) -> NDArray[np.float64]:
        if self._source is None:
            return self._buf
        last = min(k1, self._n - 1)  # the final sample reads none beyond the record
        have_end = self._start + self._buf.size
        keep = self._buf[k0 - self._start:] if k0 < have_end else np.zeros(0)
        fresh = self._source.take(last + 1 - max(k0, have_end))
        self._buf = np.ascontiguousarray(np.concatenate([keep, fresh]))
        self._start = k0
        return self._buf


def stream_relay_experiment(
    plant: Plant,
    relay: Relay | None = None,
    *,
    pid: PID | None = None,
    dt: float | None = None,
    duration: float | None = None,
    noise_std: float = 0.0,
    noise_correlation_time: float = 0.0,
    quantization: float = 0.0,
    load_disturbance: tuple[float, float] | None = None,
    setpoint: float = 0.0,
    setpoint_step: tuple[float, float] | None = None,
    operating_point: tuple[float, float] = (0.0, 0.0),
    rng: None | int | np.random.Generator | np.random.SeedSequence = None,
    max_switches: int | None = None,
    chunk_samples: int = CHUNK_SAMPLES,
) -> ExperimentStream:
    """The experiment of :func:`~relaytune.relay.simulate_relay_experiment`, window by window.

    Parameters
    ----------
    plant, relay, pid, dt, duration, noise_std, noise_correlation_time, quantization, load_disturbance, setpoint, setpoint_step, operating_point, rng, max_switches
        As for :func:`~relaytune.relay.simulate_relay_experiment`; validated here, before
        any sample is computed.
    chunk_samples : int
        Samples per window (>= 1).

    Returns
    -------
    ExperimentStream
        Iterate it once for the :class:`ExperimentChunk` windows; a diverging loop raises
        :class:`~relaytune.exceptions.SimulationError` from the iteration.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment, stream_relay_experiment
    >>> plant = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)
    >>> stream = stream_relay_experiment(plant, Relay(), duration=30.0, chunk_samples=4096)
    >>> y = np.concatenate([c.y for c in stream])
    >>> bool(np.array_equal(y, simulate_relay_experiment(plant, Relay(), duration=30.0).y))
    True
    >>> stream.metadata()["n_switches"] == stream.switch_times.size
    True
    """
    chunk_samples = check_int("chunk_samples", chunk_samples, minimum=1)
    job = prepare_job(
        plant, relay, pid=pid, dt=dt, duration=duration, noise_std=noise_std,
        noise_correlation_time=noise_correlation_time, quantization=quantization,
        load_disturbance=load_disturbance, setpoint=setpoint, setpoint_step=setpoint_step,
        operating_point=operating_point, rng=rng, max_switches=max_switches,
    )
    return ExperimentStream(job, chunk_samples)
