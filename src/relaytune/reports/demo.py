"""The demo: the reference's hardware rig, end to end, on built-in defaults (:func:`run_demo`).

The reference's rig (Chapter 4) is eight buffered RC stages, ``R = 10 kΩ``,
``C = 10 µF`` (:class:`relaytune.plants.ReferenceCircuit`), driven by a relay of
9 V (the rig's range is 6–12 V). The demo runs a relay experiment on it with
measurement noise of 2 % of the expected oscillation amplitude and a relay
hysteresis of 3 noise standard deviations (so that noise cannot chatter the
relay), writes the record (``run.csv`` and its JSON sidecar), reads it back like a
user's file, identifies an SOPDT model by every method (ML included when
installed), tunes a PID by every rule, checks each on the true circuit, and writes
``report.html`` with its figures. The static gain is given (K = 1, the buffered
RC chain's), as the reference measures it in a steady-state test.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from relaytune._validation import as_rng
from relaytune.exceptions import InvalidParameterError
from relaytune.identification import Identification
from relaytune.io import read_experiment, write_experiment
from relaytune.plants import ReferenceCircuit
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.reports.analysis import (
    ANALYSIS_METHODS,
    BASELINE,
    Analysis,
    TrueEvaluation,
    analyze_experiment,
)
from relaytune.reports.figures import FIGURES
from relaytune.reports.html import write_report
from relaytune.reports.progress import ProgressBar
from relaytune.reports.units import signal_units
from relaytune.reports.warning_groups import (
    WarningGroup,
    format_warnings,
    group_warnings,
    sources_of,
)
from relaytune.tuning import RULES, Tuning

__all__ = ["DEMO_RELAY_HEIGHT", "DemoResult", "format_summary", "run_demo"]

#: relay height in volts (the reference rig runs 6-12 V)
DEMO_RELAY_HEIGHT = 9.0
#: measurement noise std as a fraction of the expected oscillation amplitude
DEMO_NOISE_FRACTION = 0.02
#: relay hysteresis in noise standard deviations
DEMO_HYSTERESIS_SIGMAS = 3.0
#: samples per period and recorded periods
DEMO_SAMPLES_PER_PERIOD = 400
DEMO_PERIODS = 25
#: tunings listed in the terminal summary (the report has all of them)
SUMMARY_RULES = ("auto", "simc", "amigo", "imc", "zn", BASELINE)


@dataclass(frozen=True)
class DemoResult:
    """What the demo produced.

    Attributes
    ----------
    out_dir : Path
    report : Path
        ``report.html``.
    data, sidecar : Path
        ``run.csv`` and its JSON sidecar.
    figures : tuple of Path
        The PNGs (``report_figures/*.png``).
    analysis : Analysis
    summary : str
        The table printed on the terminal.
    elapsed : float
        Wall-clock seconds.
    """

    out_dir: Path
    report: Path
    data: Path
    sidecar: Path
    figures: tuple[Path, ...]
    analysis: Analysis
    summary: str
    elapsed: float


def _f(x: Any, width: int = 9) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return f"{'-':>{width}}"
    if not math.isfinite(v):
        return f"{'inf' if v == math.inf else '-':>{width}}"
    return f"{v:>{width}.4g}"


def _refs(groups: list[WarningGroup], method: str) -> str:
    return " ".join(f"W{g.number}" for g in sources_of(groups, f"identification {method}")) or "-"


def format_summary(analysis: Analysis, rules: tuple[str, ...] = SUMMARY_RULES,
                   warnings: list[WarningGroup] | None = None) -> str:
    """A short plain-text table of the identifications and the main tunings, then every
    warning once with its sources (`warnings`, default :func:`group_warnings` of `analysis`).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=40.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",), rules=("simc",))
    >>> print(format_summary(a).splitlines()[2])
    identification (FOPDT)
    """
    lc = analysis.limit_cycle
    groups = group_warnings(analysis) if warnings is None else warnings
    y_unit = signal_units(analysis.recording)["y"]
    lines = [(f"limit cycle: period {lc.period:.4g} s, amplitude {lc.amplitude:.4g}"
              f"{' ' + y_unit if y_unit else ''}, {lc.cycles_used} cycles used"), "",
             f"identification ({analysis.structure.upper()})",
             f"  {'method':<10} {'used':<10} {'K':>9} {'T1':>9} {'D':>9}  warnings"]
    for key, res in analysis.identifications.items():
        mark = "*" if key == analysis.recommended_method else " "
        if isinstance(res, Identification):
            p = res.parameters
            lines.append(f"{mark} {key:<10} {res.method:<10} {_f(p.get('K'))} {_f(p.get('T1'))} "
                         f"{_f(p.get('D'))}  {_refs(groups, key)}")
        else:
            lines.append(f"{mark} {key:<10} {'-':<10} {'':>9} {'':>9} {'':>9}  {res[:70]}")
    truth = analysis.true_plant is not None
    head = f"  {'rule':<15} {'kp':>9} {'ki':>9} {'kd':>9} {'Ms model':>9}"
    if truth:
        head += f" {'Ms true':>9} {'IAE true':>9}"
    lines += ["", "tuning (PID, parallel gains)" if analysis.controller == "pid" else "tuning (PI)", head]
    for rule in rules:
        tu = analysis.tunings.get(rule)
        if not isinstance(tu, Tuning):
            continue
        mark = "*" if rule == analysis.recommended_rule else " "
        name = f"{rule}={tu.rule}" if tu.rule != rule else rule
        row = f"{mark} {name:<15} {_f(tu.kp)} {_f(tu.ki)} {_f(tu.kd)} {_f(tu.ms)}"
        if truth:
            ev = analysis.true.get(rule)
            row += (f" {_f(ev.ms)} {_f(ev.iae_load)}" if isinstance(ev, TrueEvaluation)
                    else f" {'-':>9} {'-':>9}")
        lines.append(row)
    lines += ["", f"recommended (*): {analysis.recommendation}", "", format_warnings(groups)]
    return "\n".join(lines)


def run_demo(
    out_dir: str | os.PathLike[str] = "relaytune-demo",
    *,
    seed: int = 0,
    progress: bool = True,
    stream: IO[str] | None = None,
) -> DemoResult:
    """Run the demo: relay experiment on the reference rig -> identification -> tuning -> report.

    Parameters
    ----------
    out_dir : path-like
        Directory for ``run.csv`` (+ ``run.json``), ``report.html`` and
        ``report_figures/`` (created).
    seed : int
        Seed of the measurement noise (the same seed gives the same files, up to the
        report's time stamp).
    progress : bool
        Show a progress bar on stderr.
    stream : file, optional
        Where the summary table is written; default stdout. ``None`` with
        ``progress=False`` still writes to stdout; pass ``io.StringIO()`` to capture it.

    Returns
    -------
    DemoResult

    Examples
    --------
    >>> import tempfile, io
    >>> res = run_demo(tempfile.mkdtemp(), progress=False, stream=io.StringIO())  # doctest: +SKIP
    >>> res.report.name  # doctest: +SKIP
    'report.html'
    """
    start = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"`out_dir` must be a directory; {out} is a file. Choose another --out.")
    out.mkdir(parents=True, exist_ok=True)
    rng = as_rng(seed)
    plant = ReferenceCircuit()
    methods = ANALYSIS_METHODS
    n_rules = len(RULES) + 1
    bar = ProgressBar(3 + 1 + len(methods) + 2 * n_rules + 1 + len(FIGURES), enabled=progress,
                      desc="relaytune demo")
    try:
        bar.step("simulate")
        w180 = plant.phase_crossover()
        period = 2.0 * math.pi / w180
        # describing-function estimate of the amplitude sets the noise level
        amplitude = 4.0 * DEMO_RELAY_HEIGHT * abs(complex(plant.frequency_response(w180))) / math.pi
        sigma = DEMO_NOISE_FRACTION * amplitude
        relay = Relay(amplitude=DEMO_RELAY_HEIGHT, hysteresis=DEMO_HYSTERESIS_SIGMAS * sigma)
        exp = simulate_relay_experiment(plant, relay, dt=period / DEMO_SAMPLES_PER_PERIOD,
                                        duration=DEMO_PERIODS * period, noise_std=sigma, rng=rng)
        bar.step("write run.csv")
        # the rig measures and drives in volts: the figures and tables say so
        data, sidecar = write_experiment(exp.to_recording(), out / "run.csv",
                                         metadata={"units": {"y": "V", "u": "V"}})
        bar.step("read run.csv")
        rec = read_experiment(data)
        analysis = analyze_experiment(rec, model="sopdt", true_plant=plant, gain=1.0,
                                      methods=methods, controller="pid", progress=bar.step)
        report = write_report(analysis, out / "report.html", progress=bar.step)
    finally:
        bar.close()
    figures = tuple(sorted((out / "report_figures").glob("*.png")))
    summary = format_summary(analysis)
    elapsed = time.perf_counter() - start
    text = (f"relaytune demo: {plant.spec} (reference rig), relay {DEMO_RELAY_HEIGHT:g} V, "
            f"noise std {sigma:.3g} V, hysteresis {relay.hysteresis:.3g} V\n\n{summary}\n\n"
            f"report:  {report}\ndata:    {data} (+ {Path(sidecar).name})\n"
            f"figures: {out / 'report_figures'}\n"
            f"done in {elapsed:.1f} s\n")
    target = stream if stream is not None else sys.stdout
    target.write(text)
    return DemoResult(out_dir=out, report=report, data=Path(data), sidecar=Path(sidecar),
                      figures=figures, analysis=analysis, summary=summary, elapsed=elapsed)
