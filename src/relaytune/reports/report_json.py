"""The object ``relaytune report --json`` prints (schema: ``docs/report-json.md``).

Full precision everywhere (the page rounds to 4 significant digits); non-finite numbers
become ``null`` when printed.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from relaytune.reports.analysis import Analysis
from relaytune.reports.units import signal_units
from relaytune.reports.warning_groups import WarningGroup, group_warnings

__all__ = ["REPORT_SCHEMA_VERSION", "report_dict"]

#: version of the ``relaytune report --json`` object; raised on any incompatible change
REPORT_SCHEMA_VERSION = 1


def report_dict(analysis: Analysis, *, report: str | Path | None = None,
                figures: Iterable[str | Path] = (),
                warnings: Sequence[WarningGroup] | None = None) -> dict[str, Any]:
    """The ``report --json`` object: :meth:`Analysis.to_dict` plus the schema version, the
    signals' units, the grouped warnings, and the files written.

    Parameters
    ----------
    analysis : Analysis
    report : path, optional
        The HTML page written.
    figures : iterable of path
        The PNGs written (keyed by their stem in the output).
    warnings : sequence of WarningGroup, optional
        The page's grouped warnings (default :func:`group_warnings` of `analysis`).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.reports import analyze_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=40.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",), rules=("simc",))
    >>> d = report_dict(a)
    >>> d["schema_version"], d["units"], round(d["identifications"]["exact"]["T1"], 2)
    (1, {'t': 's', 'y': None, 'u': None}, 2.0)
    """
    groups = group_warnings(analysis) if warnings is None else list(warnings)
    return {
        "schema_version": REPORT_SCHEMA_VERSION,
        **analysis.to_dict(),
        "units": signal_units(analysis.recording),
        "warning_groups": [g.to_dict() for g in groups],
        "report": None if report is None else str(report),
        "figures": {Path(p).stem: str(p) for p in figures},
    }
