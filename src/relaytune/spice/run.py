"""Run the reference relay rig in ngspice and return the experiment as a :class:`Recording`.

ngspice runs in batch mode as a subprocess in a temporary directory; its
``wrdata`` output (ASCII columns ``time v(u) v(y)`` on a uniform grid, like an
oscilloscope) becomes ``t, u, y`` of a :class:`~relaytune.signals.Recording`
whose metadata hold the circuit parameters, the ngspice version and
``source='ngspice'``, so the run flows through measurement and
identification exactly like a bench recording.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_rng, check_positive
from relaytune.exceptions import (
    ExternalToolError,
    InvalidDataError,
    InvalidParameterError,
    LimitCycleNotFoundError,
)
from relaytune.signals import Recording, measure_limit_cycle
from relaytune.spice.netlist import CircuitParameters, netlist_text

__all__ = [
    "DEFAULT_PERIODS",
    "STEPS_PER_PERIOD",
    "SpiceTrace",
    "compare_with_simulation",
    "default_spice_settings",
    "find_ngspice",
    "parse_wrdata",
    "run_spice",
]

#: internal and output steps per estimated oscillation period
STEPS_PER_PERIOD = 2000
#: default record length in estimated periods (plus settling, see default_spice_settings)
DEFAULT_PERIODS = 40
#: most output samples a default run may produce
MAX_SAMPLES = 2_000_000
INSTALL_HINT = "install it with `sudo apt-get install ngspice` (Debian/Ubuntu) or from ngspice.sourceforge.io"
_OUTPUT = "relaytune_spice.dat"
_NETLIST = "relaytune_rig.cir"
_LOG_LINES = 15


def find_ngspice(executable: str | None = None) -> str:
    """Path of the ngspice binary (`executable`, else ``ngspice`` on PATH).

    Raises
    ------
    ExternalToolError
        If it cannot be found, with the install command.
    """
    name = executable or "ngspice"
    found = shutil.which(name)
    if found is None:
        raise ExternalToolError(f"ngspice was not found (looked for {name!r} on PATH); {INSTALL_HINT}.")
    return found


def default_spice_settings(params: CircuitParameters) -> tuple[float, float]:
    """Default ``(duration, step)`` in seconds for `params`.

    The period is estimated from the circuit's exact ultimate period ``Pu``
    (the ideal-relay period is within 1 % of it for this circuit): the run
    lasts 40 periods plus five times the slowest time constant (settling), and
    the step is ``Pu/2000`` so the comparator switching is resolved.
    """
    _, pu = params.plant.ultimate_point()
    duration = DEFAULT_PERIODS * pu + 5.0 * max(params.time_constants)
    step = pu / STEPS_PER_PERIOD
    if duration / step > MAX_SAMPLES:
        step = duration / MAX_SAMPLES
    return float(duration), float(step)


class SpiceTrace(NamedTuple):
    """The relay input and circuit output ngspice wrote, on its time steps (seconds, volts)."""

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]


def parse_wrdata(path: str | Path) -> SpiceTrace:
    """Read an ngspice ``wrdata`` file with columns ``time v(u) v(y)`` -> ``SpiceTrace(t, u, y)``.

    Accepts the single-scale form (``set wr_singlescale``) and the default
    paired form (``t u t y``), with or without the header line. Repeated time
    stamps (breakpoints) keep their last value.

    Raises
    ------
    ExternalToolError
        If the file is missing, empty, not numeric, or has non-finite values.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "o.dat"
    >>> _ = p.write_text(" time v(u) v(y)\\n 0.0 1.0 -0.01\\n 0.1 1.0 0.02\\n")
    >>> t, u, y = parse_wrdata(p)
    >>> t.tolist(), y.tolist()
    ([0.0, 0.1], [-0.01, 0.02])
    """
    path = Path(path)
    if not path.is_file():
        raise ExternalToolError(f"ngspice wrote no output file {path.name!r}.")
    rows: list[list[float]] = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for k, line in enumerate(fh):
            parts = line.split()
            if not parts:
                continue
            try:
                rows.append([float(x) for x in parts])
            except ValueError:
                if k == 0 and not rows:
                    continue  # the vector-name header
                raise ExternalToolError(
                    f"ngspice output {path.name!r} line {k + 1} is not numeric: {line.strip()[:80]!r}."
                ) from None
    if not rows:
        raise ExternalToolError(f"ngspice output {path.name!r} holds no data rows.")
    width = len(rows[0])
    if width not in (3, 4) or any(len(r) != width for r in rows):
        raise ExternalToolError(
            f"ngspice output {path.name!r} must have 3 (t u y) or 4 (t u t y) columns on every row; "
            f"got {sorted({len(r) for r in rows})}."
        )
    data = np.asarray(rows, dtype=np.float64)
    if not np.all(np.isfinite(data)):
        raise ExternalToolError(
            f"ngspice output {path.name!r} holds NaN or infinite values: the simulation diverged."
        )
    t, u, y = (data[:, 0], data[:, 1], data[:, 2]) if width == 3 else (data[:, 0], data[:, 1],
                                                                        data[:, 3])
    # keep the last sample of each repeated time stamp; drop any step backwards
    keep = np.append(np.diff(t) > 0, True)
    t, u, y = t[keep], u[keep], y[keep]
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ExternalToolError(f"ngspice output {path.name!r} has no increasing time column.")
    return SpiceTrace(t, u, y)


def _ngspice_version(log: str) -> str:
    m = re.search(r"ngspice[- ](\d+[\w.+-]*)", log)
    return m.group(1) if m else "unknown"


def _log_tail(log: str, n: int = _LOG_LINES) -> str:
    lines = [ln for ln in log.splitlines() if ln.strip()]
    return "\n".join(lines[-n:]) if lines else "(no output)"


def _check_oscillation(t: NDArray[np.float64], u: NDArray[np.float64], vsat: float) -> int:
    """Count full relay switchings (u crossing between ±vsat/2) in the second half; need 4."""
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    state = np.where(u[half] > 0.5 * vsat, 1, np.where(u[half] < -0.5 * vsat, -1, 0))
    state = state[state != 0]
    switches = int(np.count_nonzero(np.diff(state))) if state.size else 0
    if switches < 4:
        raise LimitCycleNotFoundError(
            f"the circuit does not oscillate: the comparator output switched between ±vsat/2 "
            f"{switches} time(s) in the second half of the run (t = {t[-1] / 2:.3g}..{t[-1]:.3g} s; "
            "at least 4 are needed for 2 cycles). Increase `comparator_gain` (a loop gain "
            "below the ultimate gain damps out), lower `hysteresis`, or lengthen `duration`."
        )
    return switches


def run_spice(params: CircuitParameters, *, duration: float | None = None,
              step: float | None = None, rng: Any = None, keep_files: bool = False,
              dt: float | None = None,
              executable: str | None = None, timeout: float = 600.0,
              workdir: str | Path | None = None) -> Recording:
    """Simulate the relay rig in ngspice (batch mode) and return ``t, u, y``.

    Parameters
    ----------
    params : CircuitParameters
        The circuit.
    duration : float, optional
        Circuit time in seconds; default 40 estimated periods plus 5 times the
        slowest time constant (about 61 s for the default circuit).
    step : float, optional
        Output interval and largest internal step in seconds; default the
        estimated period / 2000 (0.76 ms for the default circuit).
    rng : None, int or numpy Generator
        Source of the measurement noise (``params.noise_std``); only used then.
    keep_files : bool
        Keep the netlist, the ngspice log and the raw data (in `workdir`, or a
        temporary directory named in ``metadata['spice_dir']``).
    dt : float, optional
        Same as `step` (the name used by the simulators); give one of them.
    executable : str, optional
        ngspice binary (default ``ngspice`` on PATH).
    timeout : float
        Seconds ngspice may run before it is stopped.
    workdir : path, optional
        Directory for the ngspice files (created if missing).

    Returns
    -------
    Recording
        ``t`` (s), ``u`` = comparator output (V), ``y`` = last-stage output (V,
        with noise when ``noise_std > 0``), ``y_true`` = noise-free ``y`` when
        noise was added; metadata: ``source='ngspice'``, ``ngspice_version``,
        ``circuit`` (the parameters), ``plant`` (spec of eq. 4.3),
        ``relay_height`` (vsat), ``hysteresis``, ``duration``, ``step``, ``units``.

    Raises
    ------
    ExternalToolError
        ngspice is missing (with the install command), fails or times out
        (with the last lines of its log), or writes unusable output.
    LimitCycleNotFoundError
        The circuit does not oscillate (fewer than 2 relay cycles in the second
        half of the run).
    InvalidParameterError
        Bad arguments.

    Examples
    --------
    >>> from relaytune.spice import CircuitParameters, run_spice
    >>> rec = run_spice(CircuitParameters(vsat=10.0), duration=10.0)  # doctest: +SKIP
    >>> rec.metadata["source"], float(rec.u.max().round(3))  # doctest: +SKIP
    ('ngspice', 10.0)
    """
    if not isinstance(params, CircuitParameters):
        raise InvalidParameterError(
            f"`params` must be a CircuitParameters; got {type(params).__name__}. Build one with "
            "CircuitParameters(vsat=..., resistances=..., capacitances=...)."
        )
    if dt is not None:
        if step is not None:
            raise InvalidParameterError(
                f"give `step` or its alias `dt`, not both; got step={step!r}, dt={dt!r}."
            )
        step = dt
    d_default, s_default = default_spice_settings(params)
    duration = d_default if duration is None else check_positive("duration", duration, unit="s")
    step = s_default if step is None else check_positive("step", step, unit="s")
    if duration / step < 10 or duration / step > 20 * MAX_SAMPLES:
        raise InvalidParameterError(
            f"`duration`/`step` must give between 10 and {20 * MAX_SAMPLES} samples; got "
            f"duration={duration:g} s, step={step:g} s."
        )
    timeout = check_positive("timeout", timeout, unit="s")
    gen = as_rng(rng) if params.noise_std > 0 else None
    binary = find_ngspice(executable)

    if workdir is not None:
        directory = Path(workdir)
        directory.mkdir(parents=True, exist_ok=True)
        temporary = False
    else:
        # mkdtemp, not TemporaryDirectory: its finalizer would delete kept files
        directory = Path(tempfile.mkdtemp(prefix="relaytune-spice-"))
        temporary = True
    try:
        netlist = directory / _NETLIST
        netlist.write_text(netlist_text(params, duration=duration, max_step=step, step=step,
                                        output=_OUTPUT), encoding="utf-8")
        output = directory / _OUTPUT
        output.unlink(missing_ok=True)
        log = _run_ngspice(binary, netlist, directory, timeout)
        (directory / "ngspice.log").write_text(log, encoding="utf-8")
        try:
            t, u, y = parse_wrdata(output)
        except ExternalToolError as err:
            raise ExternalToolError(f"{err} Last lines of the ngspice log:\n{_log_tail(log)}") from None
        version = _ngspice_version(log)
    finally:
        if temporary and not keep_files:
            shutil.rmtree(directory, ignore_errors=True)
    _check_oscillation(t, u, params.vsat)

    y_true = None
    if gen is not None:
        y_true = y
        y = y + gen.normal(0.0, params.noise_std, size=y.size)
    meta = {
        "source": "ngspice",
        "ngspice_version": version,
        "circuit": params.to_dict(),
        "plant": params.plant.spec,
        "relay_height": params.vsat,
        "hysteresis": params.hysteresis,
        "noise_std": params.noise_std,
        "duration": float(t[-1]),
        "step": step,
        "units": {"t": "s", "u": "V", "y": "V"},
        "signals": {"u": "comparator output", "y": "last-stage output (comparator input)"},
    }
    if keep_files:
        meta["spice_dir"] = str(directory)
    try:
        return Recording(t=t, y=y, u=u, y_true=y_true, metadata=meta)
    except InvalidDataError as err:  # pragma: no cover - parse_wrdata already checks this
        raise ExternalToolError(f"ngspice output is unusable: {err}") from None


def _run_ngspice(binary: str, netlist: Path, directory: Path, timeout: float) -> str:
    try:
        proc = subprocess.run(
            [binary, "-b", netlist.name], cwd=directory, capture_output=True, text=True,
            errors="replace", timeout=timeout, check=False, stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired as err:
        out = (err.stdout or "") if isinstance(err.stdout, str) else ""
        raise ExternalToolError(
            f"ngspice did not finish within {timeout:g} s (`timeout`); shorten `duration` or enlarge "
            f"`step`. Last lines of its log:\n{_log_tail(out)}"
        ) from None
    except OSError as err:
        raise ExternalToolError(f"ngspice ({binary}) could not be started: {err}; {INSTALL_HINT}.") from None
    log = (proc.stdout or "") + (proc.stderr or "")
    fatal = re.search(r"^\s*(error|fatal)\b.*$", log, flags=re.IGNORECASE | re.MULTILINE)
    if proc.returncode != 0 or fatal or "simulation(s) aborted" in log:
        raise ExternalToolError(
            f"ngspice failed (exit status {proc.returncode}) on {netlist.name}. Last lines of its "
            f"log:\n{_log_tail(log)}"
        )
    return log


def compare_with_simulation(params: CircuitParameters, *, duration: float | None = None,
                            executable: str | None = None) -> dict[str, float]:
    """The ngspice limit cycle next to relaytune's own simulation of the same transfer function.

    relaytune simulates ``params.plant`` (eq. 4.3) under an ideal relay of
    height ``vsat`` with the circuit's hysteresis, so the differences are what
    the op-amp models (finite gain, slew rate, buffer gain and bandwidth) and
    the SPICE integration add. Both are measured the same way
    (:func:`relaytune.signals.measure_limit_cycle`).

    Returns
    -------
    dict
        ``period_spice``, ``period_relaytune``, ``amplitude_spice``,
        ``amplitude_relaytune`` (s, V) and ``period_error``, ``amplitude_error``
        (relative, spice/relaytune - 1).

    Examples
    --------
    >>> from relaytune.spice import CircuitParameters, compare_with_simulation
    >>> diff = compare_with_simulation(CircuitParameters.realistic())  # doctest: +SKIP
    >>> abs(diff["amplitude_error"]) < 1e-3  # doctest: +SKIP
    True
    """
    from relaytune.relay import Relay, simulate_relay_experiment

    rec = run_spice(params, duration=duration, executable=executable)
    exp = simulate_relay_experiment(params.plant, Relay(amplitude=params.vsat,
                                                        hysteresis=params.hysteresis),
                                    duration=float(rec.t[-1]))
    ours = measure_limit_cycle(exp.to_recording(), relay_height=params.vsat)
    spice = measure_limit_cycle(rec, relay_height=params.vsat)
    return {
        "period_spice": spice.period, "period_relaytune": ours.period,
        "amplitude_spice": spice.amplitude, "amplitude_relaytune": ours.amplitude,
        "period_error": spice.period / ours.period - 1.0,
        "amplitude_error": spice.amplitude / ours.amplitude - 1.0,
    }
