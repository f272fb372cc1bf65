"""An analysis's warnings, each said once with every stage that raised it.

:attr:`Analysis.warnings <relaytune.reports.analysis.Analysis.warnings>` holds
``'<stage>: <message>'`` strings, and several stages often say the same thing (the
method 'auto' repeats the method it chose; the ML model repeats a residual). The
report page, the terminal summary of ``relaytune report`` and ``report --json`` all show
:func:`group_warnings`: one entry per distinct message, in order of first appearance,
with its sources (stage and method).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["WarningGroup", "format_warnings", "group_warnings", "sources_of"]


@dataclass(frozen=True, slots=True)
class WarningGroup:
    """One distinct warning message and the stages that raised it.

    Attributes
    ----------
    number : int
        1-based position in the list (the report's ``W<number>`` anchors).
    message : str
    sources : tuple of str
        Stages in order, e.g. ``('identification harmonic', 'identification auto')``.
    """

    number: int
    message: str
    sources: tuple[str, ...]

    @property
    def anchor(self) -> str:
        """The HTML id of this warning in the report (``'w3'``)."""
        return f"w{self.number}"

    def to_dict(self) -> dict[str, Any]:
        """``{'message': ..., 'sources': [...]}``."""
        return {"message": self.message, "sources": list(self.sources)}


def _split(text: str) -> tuple[str, str]:
    stage, sep, message = text.partition(": ")
    if not sep or not stage or len(stage) > 40:
        return "analysis", text
    return stage, message


def group_warnings(analysis: Any, extra: Iterable[tuple[str, str]] = ()) -> list[WarningGroup]:
    """The analysis's warnings grouped by message (see the module notes).

    Parameters
    ----------
    analysis : Analysis
        Its ``warnings`` (``'<stage>: <message>'``) are grouped.
    extra : iterable of (source, message)
        More warnings to add (e.g. a figure that could not be drawn).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> a = SimpleNamespace(warnings=("identification harmonic: poor fit", "identification auto: "
    ...                               "poor fit", "limit cycle: noisy"))
    >>> [(g.message, g.sources) for g in group_warnings(a)]
    [('poor fit', ('identification harmonic', 'identification auto')), ('noisy', ('limit cycle',))]
    """
    order: dict[str, list[str]] = {}
    pairs = [_split(str(w)) for w in getattr(analysis, "warnings", ())] + list(extra)
    for stage, message in pairs:
        sources = order.setdefault(message, [])
        if stage not in sources:
            sources.append(stage)
    return [WarningGroup(i + 1, msg, tuple(src)) for i, (msg, src) in enumerate(order.items())]


def sources_of(groups: Iterable[WarningGroup], stage: str) -> list[WarningGroup]:
    """The groups that `stage` (e.g. ``'identification harmonic'``) contributed to."""
    return [g for g in groups if stage in g.sources]


def format_warnings(groups: list[WarningGroup], *, width: int = 100) -> str:
    """Plain-text list for a terminal: ``W1 [sources] message`` per line (wrapped).

    Examples
    --------
    >>> print(format_warnings([WarningGroup(1, "poor fit", ("identification fit",))]))
    1 warning:
      W1 [identification fit] poor fit
    """
    import textwrap

    if not groups:
        return "no warnings."
    lines = [f"{len(groups)} warning{'s' if len(groups) != 1 else ''}:"]
    for g in groups:
        head = f"  W{g.number} [{', '.join(g.sources)}] "
        lines += textwrap.wrap(g.message, width=width, initial_indent=head,
                               subsequent_indent=" " * 6, break_on_hyphens=False) or [head]
    return "\n".join(lines)
