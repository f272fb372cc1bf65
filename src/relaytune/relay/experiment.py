"""Relay-feedback experiments: offline (relay alone) and online (relay in parallel with a PID)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from relaytune._engine import layout as engine_status
from relaytune._validation import (
    as_float,
    as_rng,
    check_int,
    check_nonnegative,
    check_positive,
    check_rng,
)
from relaytune.exceptions import (
    InvalidParameterError,
    NoCrossoverError,
    RelayTuneError,
    SimulationError,
)
from relaytune.plants import Plant, StateSpaceRealization, as_plant
from relaytune.plants._discretize import discretize
from relaytune.relay._noise import NoiseSource
from relaytune.relay._runner import run_single
from relaytune.relay.elements import Relay
from relaytune.relay.oscillation import MIN_SAMPLES_PER_PERIOD
from relaytune.relay.pid import PID
from relaytune.signals import Recording

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ExperimentSettings",
    "RelayExperiment",
    "default_duration",
    "default_step",
    "experiment_metadata",
    "simulate_relay_experiment",
    "step_count",
]

#: samples per (estimated) oscillation period used by the default step
SAMPLES_PER_PERIOD = 250
#: largest number of samples a default experiment may have
MAX_DEFAULT_STEPS = 2_000_000
#: largest number of samples of any experiment (in memory its signals take 40 bytes a sample)
MAX_STEPS = 50_000_000


@dataclass(frozen=True, slots=True)
class ExperimentSettings:
    """Everything besides the plant and relay that produced an experiment.

    Attributes
    ----------
    dt : float
        Sample interval in seconds.
    duration : float
        Length of the record in seconds.
    scheme : {'offline', 'online'}
        Relay alone (reference Fig. 1.1) or relay in parallel with a PID (Fig. 1.2).
    noise_std : float
        Standard deviation of the additive measurement noise (output units).
    noise_correlation_time : float
        0 for white noise, else the correlation time (s) of first-order coloured noise.
    quantization : float
        Sensor quantisation step (output units), 0 for none.
    load_disturbance : tuple of float or None
        ``(time_s, size)`` of a step added to the plant input.
    setpoint : float
        Setpoint ``r`` (output units).
    setpoint_step : tuple of float or None
        ``(time_s, size)`` of a setpoint step (closed-loop tests).
    operating_point : tuple of float
        ``(u0, y0)``: the plant input and output at rest. Signals are
        ``u = u0 + relay + PID`` and ``y = y0 + G (u - u0)``.
    seed : int or None
        The integer seed when one was given (for the record).
    """

    dt: float
    duration: float
    scheme: Literal["offline", "online"] = "offline"
    noise_std: float = 0.0
    noise_correlation_time: float = 0.0
    quantization: float = 0.0
    load_disturbance: tuple[float, float] | None = None
    setpoint: float = 0.0
    setpoint_step: tuple[float, float] | None = None
    operating_point: tuple[float, float] = (0.0, 0.0)
    seed: int | None = None


@dataclass(frozen=True, slots=True)
class RelayExperiment:
    """The result of :func:`simulate_relay_experiment`.

    Attributes
    ----------
    t : ndarray
        Sample times in seconds.
    u : ndarray
        Plant input (relay output, plus PID in the online scheme) at each sample.
    y : ndarray
        Measured output (with noise and quantisation).
    y_true : ndarray
        Noise-free plant output.
    r : ndarray
        Setpoint.
    switch_times : ndarray
        Relay switching instants in seconds (exact crossings in ``exact`` mode).
    plant : Plant
    relay : Relay
    pid : PID or None
    settings : ExperimentSettings
    switches_truncated : bool
        True if more switches occurred than were stored.
    """

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    y_true: NDArray[np.float64]
    r: NDArray[np.float64]
    switch_times: NDArray[np.float64]
    plant: Plant
    relay: Relay
    pid: PID | None
    settings: ExperimentSettings
    switches_truncated: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def metadata(self) -> dict[str, Any]:
        """JSON-ready provenance: plant spec, relay, PID and settings (the CSV sidecar)."""
        return experiment_metadata(self.plant, self.relay, self.pid, self.settings,
                                   int(self.switch_times.size))

    def to_recording(self) -> Recording:
        """The experiment as a :class:`~relaytune.signals.Recording` (what a rig would log)."""
        return Recording(t=self.t, y=self.y, u=self.u, r=self.r, y_true=self.y_true,
                         metadata=self.metadata())

    def plot(self, ax: Any = None) -> Figure:
        """Plot ``u`` and ``y`` against time; returns the matplotlib figure."""
        from relaytune.relay._plot import plot_experiment

        return plot_experiment(self, ax=ax)


def experiment_metadata(plant: Plant, relay: Relay, pid: PID | None,
                        settings: ExperimentSettings, n_switches: int) -> dict[str, Any]:
    """The sidecar of an experiment: plant spec, relay, PID, settings and switch count."""
    from relaytune import __version__

    return {
        "source": "relaytune.simulate",
        "relaytune_version": __version__,
        "plant": plant.spec,
        "relay": {
            "amplitude": relay.amplitude,
            "hysteresis": relay.hysteresis,
            "bias": relay.bias,
            "high": relay.high,
            "low": relay.low,
            "switching": relay.switching,
            "output_limits": list(relay.output_limits) if relay.output_limits else None,
        },
        "pid": None if pid is None else {
            "kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "tf": pid.tf,
            "setpoint_weight": pid.setpoint_weight,
            "derivative_weight": pid.derivative_weight,
            "tracking_time": pid.effective_tracking_time,
        },
        "settings": {k: (list(v) if isinstance(v, tuple) else v)
                     for k, v in asdict(settings).items()},
        "n_switches": int(n_switches),
    }


def default_step(plant: Plant, relay: Relay | None = None) -> float:
    """Default sample interval: the estimated oscillation period / 250.

    The period is estimated from the describing function (``2 pi / w180``). A
    few hundred samples per period is what a logger records and what the
    identification needs: the harmonic and fit methods are exact at any sampling
    (the switches are located between samples), and a record stays small
    (``--dt`` asks for finer sampling).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import default_step
    >>> round(default_step(FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0)), 6)
    0.0154
    """
    period = _estimated_period(plant)
    return float(period / SAMPLES_PER_PERIOD)


def default_duration(plant: Plant, relay: Relay | None = None, *, cycles: int = 30) -> float:
    """Default record length: `cycles` estimated periods plus five slowest time constants.

    The settling allowance lets the transient (and, with a biased relay, the
    shift of the mean) die out before the cycles that are analysed.
    """
    period = _estimated_period(plant)
    settle = 5.0 * max([*plant._time_constants(), plant.dead_time, period])
    if not plant.stable:
        settle = 5.0 * period
    duration = float(cycles * period + settle)
    if not math.isfinite(duration):
        raise InvalidParameterError(
            f"the default record of `plant` {plant.spec} would last {duration:g} s (its dead time "
            "or time constants are too long to settle); give `duration` and `dt`."
        )
    return duration


def _estimated_period(plant: Plant) -> float:
    """The describing-function period ``2 pi / w180`` that the defaults are sized to."""
    try:
        # a dead time of 1e308 s overflows the phase on the search grid: judged just below
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            period = 2.0 * np.pi / plant.phase_crossover()
    except NoCrossoverError:
        raise InvalidParameterError(
            f"`plant` {plant.spec} never reaches -180 degrees of phase (no dead time), so no "
            "default record length and sample interval follow from it; give `dt` and `duration` "
            "(and a relay with hysteresis: an ideal one cannot make it oscillate)."
        ) from None
    if not (math.isfinite(period) and period > 0.0):
        raise InvalidParameterError(
            f"the estimated oscillation period of `plant` {plant.spec} is {period:g} s; give `dt` "
            "and `duration`."
        )
    return float(period)


def step_count(duration: float, dt: float, *, limit: int = MAX_STEPS) -> int:
    """Samples of a record of `duration` seconds at interval `dt`: ``round(duration/dt) + 1``.

    Raises
    ------
    InvalidParameterError
        Fewer than 3 samples, or more than `limit` (checked before any integer
        conversion, so that ``1e300 / 1e-300`` is refused, not an OverflowError).

    Examples
    --------
    >>> step_count(10.0, 0.01)
    1001
    """
    q = duration / dt
    n_steps = int(round(q)) + 1 if q < 2.0 * limit else None  # inf and NaN fail the test
    if n_steps is None or n_steps > limit:
        raise InvalidParameterError(
            f"`duration`/`dt` ({duration:.6g} s / {dt:.6g} s) asks for {q:.3g} samples, more than "
            f"the {limit:.0e} a record may hold; increase `dt` (--dt) or shorten `duration` "
            "(--duration)."
        )
    if n_steps < 3:
        raise InvalidParameterError(
            f"`duration` ({duration} s) must span at least 2 steps of `dt` ({dt} s); lengthen "
            "`duration` (--duration) or shorten `dt` (--dt)."
        )
    return n_steps


def _check_pair(name: str, value: Any, unit: str) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a pair (time_s, size); got {value!r}.") from None
    return (check_nonnegative(f"{name}[0]", a, unit=unit), as_float(f"{name}[1]", b))


def simulate_relay_experiment(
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
) -> RelayExperiment:
    """Simulate a relay-feedback experiment exactly.

    The plant is discretised with an exact zero-order hold and its dead time
    is a delay line split exactly at fractional samples (never Padé). In
    ``exact`` switching mode the relay switches at the exact crossing instant
    between samples; in ``sample`` mode at sample instants.

    Parameters
    ----------
    plant : Plant, str or control.TransferFunction
        The process: any relaytune plant, a plant spec (``'fopdt:K=1,T1=10,D=1'``) or a
        python-control system, converted by :func:`~relaytune.plants.as_plant` (its dead
        time is its ``dead_time`` attribute, as :meth:`Plant.to_control` sets it).
    relay : Relay, optional
        The relay; default an ideal relay of height 1. Pass ``None`` together
        with `pid` for a plain closed loop without relay.
    pid : PID, optional
        A PID in parallel with the relay (the online scheme, reference Fig. 1.2).
    dt : float, optional
        Sample interval in seconds; default :func:`default_step`.
    duration : float, optional
        Record length in seconds; default :func:`default_duration`.
    noise_std : float
        Standard deviation of the measurement noise (output units).
    noise_correlation_time : float
        0 for white noise, else the correlation time (s) of first-order coloured noise.
    quantization : float
        Sensor quantisation step (output units) of the recorded ``y`` (and of the
        value a ``sample``-mode relay decides on).
    load_disturbance : (float, float), optional
        ``(time_s, size)``: a step of `size` added to the plant input at `time_s`.
    setpoint : float
        Setpoint ``r`` (output units).
    setpoint_step : (float, float), optional
        ``(time_s, size)``: a setpoint step (for closed-loop tests).
    operating_point : (float, float)
        ``(u0, y0)``: plant input and output at rest.
    rng : None, int, SeedSequence or Generator
        Source of the noise; the same seed gives the same experiment.
    max_switches : int, optional
        Number of switching instants to store (default: all that can occur).

    Returns
    -------
    RelayExperiment

    Raises
    ------
    InvalidParameterError
        For a bad argument (negative noise, non-positive step, ...).
    SimulationError
        If the loop diverges (e.g. an unstable plant without a limit cycle).

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0),
    ...                                 Relay(amplitude=1.0), duration=30.0)
    >>> a = exp.y[exp.t > 15].max()           # exact: K h (1 - e^{-D/T1}) = 0.632121
    >>> bool(abs(a - (1 - np.exp(-1.0))) < 1e-3)
    True
    """
    job = prepare_job(
        plant, relay, pid=pid, dt=dt, duration=duration, noise_std=noise_std,
        noise_correlation_time=noise_correlation_time, quantization=quantization,
        load_disturbance=load_disturbance, setpoint=setpoint, setpoint_step=setpoint_step,
        operating_point=operating_point, rng=rng, max_switches=max_switches,
    )
    disc = discretize(job.ss, job.dt)
    y, y_true, u, sw, status, n_sw, _ = run_single(
        disc, job.n_steps, job.relay, job.pid, job.u0, job.y0, job.setpoint, job.setpoint_step,
        job.load, job.noise(), job.quantization, job.max_switches)
    return assemble_experiment(job, y, y_true, u, sw, status, n_sw)


@dataclass(slots=True)
class _Job:
    """A validated experiment request (shared by single runs and batches).

    Private and never handed to users, so not frozen: a frozen dataclass sets each of
    these 17 fields through ``object.__setattr__``, 5 us per job of a 10 000-plant batch.
    Nothing modifies a job after `prepare_job`.
    """

    plant: Plant
    relay: Relay | None
    pid: PID | None
    dt: float
    n_steps: int
    noise_std: float
    noise_tau: float
    quantization: float
    load: tuple[float, float] | None
    setpoint: float
    setpoint_step: tuple[float, float] | None
    u0: float
    y0: float
    max_switches: int
    seed: int | None
    rng: None | int | np.random.Generator | np.random.SeedSequence
    ss: StateSpaceRealization

    def settings(self, duration: float) -> ExperimentSettings:
        """The settings record of this experiment (`duration`: the time of its last sample)."""
        return ExperimentSettings(
            dt=self.dt, duration=duration, scheme="online" if self.pid is not None else "offline",
            noise_std=self.noise_std, noise_correlation_time=self.noise_tau,
            quantization=self.quantization, load_disturbance=self.load, setpoint=self.setpoint,
            setpoint_step=self.setpoint_step, operating_point=(self.u0, self.y0), seed=self.seed,
        )

    def recorded_relay(self) -> Relay:
        """The relay as recorded (a vanishing one for a plain PID loop)."""
        return self.relay if self.relay is not None else Relay(amplitude=1e-300)

    def noise(self) -> NDArray[np.float64]:
        """The measurement noise of this experiment (empty when noise-free)."""
        if self.noise_std == 0.0:
            # no Generator is built (or consumed) for a noise-free run: ~30 us per experiment
            return np.zeros(0)
        return self.noise_source().take(self.n_steps)

    def noise_source(self) -> NoiseSource:
        """The measurement noise of this experiment, sample by sample (noisy experiments only)."""
        return NoiseSource(as_rng(self.rng), self.noise_std, self.noise_tau, self.dt)


def _check_resolved(plant: Plant, dt: float) -> None:
    """Refuse a `dt` longer than half the relay period: the record could not show the cycle,
    and the exact simulation would switch inside every step (millions of times for a
    nanosecond plant sampled at 10 ms: no end in sight, and no Ctrl-C inside the kernel).
    A batch leaves this to the kernels' work budget, which marks the experiment instead."""
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            period = 2.0 * math.pi / plant.phase_crossover()
    except (RelayTuneError, ArithmeticError):
        return  # no phase crossover: the relay's own checks (or the record) say so
    if math.isfinite(period) and period < MIN_SAMPLES_PER_PERIOD * dt:
        raise InvalidParameterError(
            f"`plant` {plant.spec} oscillates under a relay with a period of about {period:.3g} s, "
            f"shorter than two samples of `dt` ({dt:.6g} s): the record could not show the cycle; "
            f"pass a `dt` (--dt) of at most {period / 20:.3g} s, or omit it (default: the period / "
            f"{SAMPLES_PER_PERIOD})."
        )


def prepare_job(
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
    check_resolved: bool = True,
) -> _Job:
    """Validate the arguments of :func:`simulate_relay_experiment` (private to the relay layer)."""
    plant = as_plant(plant)  # a python-control system (dead time: its `dead_time`) or a spec
    if relay is None and pid is None:
        relay = Relay()
    if relay is not None and not isinstance(relay, Relay):
        raise InvalidParameterError(f"`relay` must be a Relay; got {type(relay).__name__}.")
    if pid is not None and not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a PID; got {type(pid).__name__}.")
    given_dt = dt is not None
    with np.errstate(all="ignore"):  # plants at floating-point edges: checked below, not warned
        dt = default_step(plant, relay) if dt is None else check_positive("dt", dt, unit="seconds")
        if not given_dt and not (math.isfinite(dt) and dt > 0.0):
            raise InvalidParameterError(
                f"the default `dt` (the estimated period / {SAMPLES_PER_PERIOD}) of `plant` {plant.spec} "
                f"is {dt!r} s, outside double precision; pass `dt` (--dt) and `duration` (--duration)."
            )
        if check_resolved and given_dt and relay is not None and pid is None:
            _check_resolved(plant, dt)
        if duration is None:
            duration = default_duration(plant, relay)
            if not math.isfinite(duration):
                raise InvalidParameterError(
                    f"the default `duration` (30 estimated periods plus settling) of `plant` {plant.spec} "
                    "is not finite; pass `duration` (--duration) in seconds."
                )
            if not given_dt and duration / dt > MAX_DEFAULT_STEPS:
                dt = duration / MAX_DEFAULT_STEPS
    duration = check_positive("duration", duration, unit="seconds")
    n_steps = step_count(duration, dt)
    delay_steps = plant.dead_time / dt
    if not delay_steps <= MAX_STEPS:
        raise InvalidParameterError(
            f"the dead time of `plant` {plant.spec} is {delay_steps:.3g} steps of `dt` ({dt:.6g} s), "
            f"more than the {MAX_STEPS:.0e} the delay line may hold; increase `dt` (--dt) or check D."
        )
    noise_std = check_nonnegative("noise_std", noise_std)
    noise_tau = check_nonnegative("noise_correlation_time", noise_correlation_time, unit="seconds")
    quantization = check_nonnegative("quantization", quantization)
    load = _check_pair("load_disturbance", load_disturbance, "seconds")
    sp_step = _check_pair("setpoint_step", setpoint_step, "seconds")
    setpoint = as_float("setpoint", setpoint)
    try:
        u0, y0 = (as_float("operating_point[0]", operating_point[0]),
                  as_float("operating_point[1]", operating_point[1]))
    except (TypeError, IndexError):
        raise InvalidParameterError(
            f"`operating_point` must be a pair (u0, y0); got {operating_point!r}."
        ) from None
    if max_switches is None:
        max_switches = min(n_steps, 1_000_000)
    max_switches = check_int("max_switches", max_switches, minimum=0)
    check_rng(rng)
    seed = int(rng) if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) else None
    return _Job(plant=plant, relay=relay, pid=pid, dt=float(dt), n_steps=n_steps,
                noise_std=noise_std, noise_tau=noise_tau, quantization=quantization, load=load,
                setpoint=setpoint, setpoint_step=sp_step, u0=u0, y0=y0,
                max_switches=max_switches, seed=seed, rng=rng, ss=plant.state_space())


def assemble_experiment(job: _Job, y: NDArray[np.float64], y_true: NDArray[np.float64],
                        u: NDArray[np.float64], sw: NDArray[np.float64], status: int, n_sw: int,
                        *, t: NDArray[np.float64] | None = None,
                        r: NDArray[np.float64] | None = None) -> RelayExperiment:
    """Wrap kernel outputs in a RelayExperiment (`t`, `r` may be shared read-only arrays)."""
    plant = job.plant
    check_status(job, status, n_sw)
    n_steps = job.n_steps
    if t is None:
        t = np.arange(n_steps, dtype=np.float64) * job.dt
    if r is None:
        r = time_setpoint(t, job.setpoint, job.setpoint_step, job.dt)
    settings = job.settings(float(t[-1]))
    relay_rec = job.recorded_relay()
    extra = {"chatter_capped": status == engine_status.CHATTER_CAP} if status else {}
    for arr in (t, u, y, y_true, r, sw):
        arr.setflags(write=False)
    return RelayExperiment(
        t=t, u=u, y=y, y_true=y_true, r=r, switch_times=sw, plant=plant, relay=relay_rec,
        pid=job.pid, settings=settings, switches_truncated=n_sw > job.max_switches, extra=extra,
    )


def check_status(job: _Job, status: int, n_sw: int) -> None:
    """Raise :class:`SimulationError` for a run that diverged or outran what its samples show."""
    spec = job.plant.spec
    if status == engine_status.DIVERGED:
        raise SimulationError(
            f"the loop diverged for `plant` {spec}: no bounded oscillation exists "
            "(an unstable plant needs D/T1 < ln 2 for an ideal relay, or a stabilising PID)."
        )
    if status == engine_status.UNRESOLVED:
        raise SimulationError(
            f"the relay switched {n_sw} times before the simulation of `plant` {spec} stopped: "
            f"it oscillates far faster than `dt` ({job.dt:g} s) can show; give a smaller `dt` "
            "(or none: the default resolves the estimated period) or a relay with hysteresis."
        )


def time_setpoint(t: NDArray[np.float64], setpoint: float,
                  step: tuple[float, float] | None, dt: float) -> NDArray[np.float64]:
    """The setpoint signal ``r(t)`` of an experiment."""
    r = np.full(t.size, setpoint)
    if step is not None:
        r[t >= step[0] - 1e-12 * dt] += step[1]
    return r
