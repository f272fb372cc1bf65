"""A progress bar on stderr over the stages of an analysis and its report (tqdm).

:func:`relaytune.reports.analyze_experiment` and :func:`relaytune.reports.render_report`
call ``progress(stage)`` as each stage starts; :class:`ProgressBar` turns those calls into
one tqdm bar on stderr (stdout stays clean for ``--json``). The bar appears at the first
stage, so an option refused before any work prints nothing but the error.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import IO, Any

__all__ = ["ProgressBar", "analysis_steps"]


def analysis_steps(methods: Sequence[str], rules: int, *, true_plant: bool, figures: int = 0) -> int:
    """Stages :func:`analyze_experiment` (and a report of `figures` figures) reports.

    Limit cycle, one per method, one per rule and the baseline, one per rule and the
    baseline on the true plant when it is known, 'done', and one per figure.

    Examples
    --------
    >>> analysis_steps(("df", "exact"), 3, true_plant=True, figures=8)  # 1 + 2 + 4 + 4 + 1 + 8
    20
    """
    tunings = rules + 1
    return 1 + len(methods) + tunings + (tunings if true_plant else 0) + 1 + figures


class ProgressBar:
    """A tqdm bar over named stages (or nothing when disabled); a callable for ``progress=``.

    Parameters
    ----------
    total : int
        Expected number of stages.
    enabled : bool
        False: every call does nothing.
    desc : str
        Text before the bar.
    file : file, optional
        Default ``sys.stderr``.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> bar = ProgressBar(2, enabled=True, desc="demo", file=out)
    >>> bar("first"); bar("second"); bar.close()
    >>> "demo" in out.getvalue()
    True
    """

    def __init__(self, total: int, *, enabled: bool = True, desc: str = "relaytune",
                 file: IO[str] | None = None) -> None:
        self._total = max(int(total), 1)
        self._enabled = enabled
        self._desc = desc
        self._file = file
        self._bar: Any = None

    def __call__(self, stage: str) -> None:
        """Advance by one stage named `stage`."""
        self.step(stage)

    def step(self, stage: str) -> None:
        """Advance by one stage named `stage` (the bar appears at the first call)."""
        if not self._enabled:
            return
        if self._bar is None:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self._total, desc=self._desc, unit="step",
                             file=self._file if self._file is not None else sys.stderr,
                             leave=False, dynamic_ncols=True)
        self._bar.set_postfix_str(stage[:30], refresh=False)
        if self._bar.n < self._total:
            self._bar.update(1)

    def close(self) -> None:
        """Fill and remove the bar (idempotent)."""
        if self._bar is not None:
            self._bar.n = self._bar.total
            self._bar.close()
            self._bar = None
