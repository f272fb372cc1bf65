"""Reports: the evidence a person can look at.

==================================  ==================================================
:func:`analyze_experiment`          limit cycle, every identification and tuning rule
:class:`Analysis`                   its result (frozen), with ``.plot(kind)``
:mod:`.figures`                     Nyquist, Bode, steps, waveforms, closed loop
:func:`render_report`               the self-contained HTML page, in memory
:func:`write_report`                the page and its PNGs, written atomically
:func:`run_demo`                    the reference rig end to end into a directory
:func:`reproduce_examples`          the reference's Examples 1-4, its numbers and ours
==================================  ==================================================
"""

from relaytune.reports.analysis import (
    ANALYSIS_METHODS,
    BASELINE,
    Analysis,
    TrueEvaluation,
    analyze_experiment,
)
from relaytune.reports.demo import DemoResult, format_summary, run_demo
from relaytune.reports.examples import ExampleResult, format_examples, reproduce_examples
from relaytune.reports.html import SECTIONS, RenderedReport, render_report, write_report

__all__ = [
    "ANALYSIS_METHODS",
    "BASELINE",
    "SECTIONS",
    "Analysis",
    "DemoResult",
    "ExampleResult",
    "RenderedReport",
    "TrueEvaluation",
    "analyze_experiment",
    "format_examples",
    "format_summary",
    "render_report",
    "reproduce_examples",
    "run_demo",
    "write_report",
]
