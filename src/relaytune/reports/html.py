"""One self-contained HTML page for an :class:`~relaytune.reports.analysis.Analysis`.

The page has inline CSS, its figures embedded as base64 PNG ``data:`` URIs, no
scripts and no links to the network, so it can be mailed, archived or opened
offline. Every piece of text from data or results goes through
:func:`html.escape`. It is one column at most 1200 px wide (the figures' width at
150 dpi): tables scroll sideways inside the page on a narrow screen, long reasons sit
in full-width rows under their table row, numbers are shown to 4 significant digits
(``relaytune report --json`` keeps full precision), and every warning is listed once
with the stages that raised it (:mod:`relaytune.reports.warning_groups`), the tables
linking to it. :func:`render_report` builds the page in memory (pure);
:func:`write_report` writes it and the same PNGs atomically.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from relaytune import __version__
from relaytune._style import DPI
from relaytune._validation import check_choice, check_int
from relaytune.exceptions import InvalidParameterError
from relaytune.io import atomic_write_bytes, atomic_write_text
from relaytune.reports._html_format import CSS, e, record_name
from relaytune.reports._html_sections import SECTION_BUILDERS
from relaytune.reports._render import render_figures
from relaytune.reports.analysis import Analysis
from relaytune.reports.figures import FIGURES
from relaytune.reports.warning_groups import WarningGroup, group_warnings

__all__ = ["FIGURE_CAPTIONS", "SECTIONS", "RenderedReport", "render_report", "write_report"]

#: section id -> heading, in page order
SECTIONS: dict[str, str] = {
    "summary": "Summary",
    "data": "Data",
    "limit-cycle": "Limit cycle",
    "identification": "Identification",
    "tuning": "Tuning",
    "recommendation": "Recommendation",
    "warnings": "Warnings",
}
#: figure name -> (section id, caption)
FIGURE_CAPTIONS: dict[str, tuple[str, str]] = {
    "data": ("data", ("The recorded output y (measured, drawn over the noise-free trace when it is "
             "known) and the relay output u: the whole record and its last two periods.")),
    "limit_cycle": ("limit-cycle", ("Measured limit cycle: the cycles used shaded, every switch of u "
                    "marked on y (▲ to high, ▼ to low), the switching band of the noise-free y "
                    "(centre ± ε, ε the effective hysteresis) and the folded (synchronously "
                    "averaged) cycle.")),
    "waveforms": ("limit-cycle", ("The folded measured cycle with each identified model's exact "
                  "limit cycle under the same relay (and the true plant's, when known).")),
    "nyquist": ("identification", ("Nyquist plot of every identified model (and the true plant, "
                "when known) with the relay's −1/N(a) locus (a horizontal line for a hysteresis "
                "relay, the negative real axis for an ideal one), the measured point −1/N(a), the "
                "harmonics G(jkω0) estimated from the recorded cycle and (−1, 0). The overview is "
                "clipped to the critical region; the right panel zooms on the intersection "
                "(the rectangle in the overview).")),
    "bode": ("identification", ("Bode plot of the models (dead time exact) with the measured "
             "harmonics, the −180° line and each phase crossover ω180 with Pu = 2π/ω180.")),
    "step": ("identification", "Responses of the plant and the models to a unit step of u."),
    "closed_loop": ("tuning", ("Set-point step with every tuning rule: output and controller output, "
                    "on the true plant (solid) and predicted on the model (dashed), with the "
                    "actuator range.")),
    "closed_loop_load": ("tuning", ("Load step at the plant input with every tuning rule, on the "
                         "true plant (solid) and predicted on the model (dashed), with the "
                         "actuator range.")),
}


@dataclass(frozen=True)
class RenderedReport:
    """The page and its figures, in memory.

    Attributes
    ----------
    html : str
        The complete page.
    images : dict
        figure name -> PNG bytes (the same bytes embedded in the page).
    warnings : list of WarningGroup
        The warnings shown on the page (the analysis's, and any figure that could not be
        drawn), each once with its sources.
    """

    html: str
    images: dict[str, bytes]
    warnings: list[WarningGroup] = field(default_factory=list)

    def write(self, path: str | os.PathLike[str], *,
              png_dir: str | os.PathLike[str] | None = None) -> tuple[Path, tuple[Path, ...]]:
        """Write the page and its PNGs atomically; return the page's path and the PNGs'.

        `png_dir` (created) defaults to ``<stem>_figures/`` beside the page.
        """
        path = _check_target(path)
        figdir = Path(png_dir) if png_dir is not None else path.with_name(f"{path.stem}_figures")
        figdir.mkdir(parents=True, exist_ok=True)
        pngs = []
        for name, png in self.images.items():
            pngs.append(figdir / f"{name}.png")
            atomic_write_bytes(pngs[-1], png)
        atomic_write_text(path, self.html)
        return path, tuple(pngs)


def _check_target(path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    if path.is_dir():
        raise InvalidParameterError(f"`path` must be a file name for the HTML report; got a directory {path}.")
    if not path.parent.is_dir():
        raise InvalidParameterError(
            f"the directory of `path` does not exist: {path.parent}; create it or choose another path."
        )
    return path


def _figure_html(name: str, png: bytes) -> str:
    caption = FIGURE_CAPTIONS.get(name, ("", name))[1]
    data = base64.b64encode(png).decode("ascii")
    w, h = _png_size(png)
    return (f'<figure id="fig-{e(name)}"><img src="data:image/png;base64,{data}" width="{w}" '
            f'height="{h}" alt="{e(caption)}"><figcaption>{e(caption)}</figcaption></figure>')


def _png_size(png: bytes) -> tuple[int, int]:
    """Width and height of a PNG from its header (so the page reserves the space)."""
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def _figure_names(figures: Sequence[str] | None) -> tuple[str, ...]:
    if figures is None:
        return tuple(FIGURES)
    if isinstance(figures, str):
        figures = (figures,)
    return tuple(check_choice("figures", f, FIGURES) for f in figures)


def render_report(analysis: Analysis, *, figures: Sequence[str] | None = None, dpi: int = DPI,
                  progress: Callable[[str], None] | None = None,
                  jobs: int | None = None) -> RenderedReport:
    """Build the HTML page and its PNG figures in memory.

    Parameters
    ----------
    analysis : Analysis
        From :func:`relaytune.reports.analyze_experiment`.
    figures : sequence of str, optional
        Names of the figures to include (keys of
        :data:`relaytune.reports.figures.FIGURES`); default all. ``()`` gives a page of
        tables only (fast).
    dpi : int
        Resolution of the figures; default 150 (8 in = 1200 px, the page's width).
    progress : callable, optional
        Called with ``'figure <name>'`` as each figure is done.
    jobs : int, optional
        Processes that draw the figures: 1 draws them here; default 2 on Linux with two
        CPUs (a forked child draws half; the PNGs are the same bytes).

    Returns
    -------
    RenderedReport

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.reports import analyze_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=40.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",), rules=("simc",))
    >>> page = render_report(a, figures=("nyquist",))
    >>> page.html.startswith("<!DOCTYPE html>"), sorted(page.images)
    (True, ['nyquist'])
    """
    if not isinstance(analysis, Analysis):
        raise InvalidParameterError(
            f"`analysis` must be an Analysis from analyze_experiment(); got {type(analysis).__name__}."
        )
    dpi = check_int("dpi", dpi, minimum=20)
    names = _figure_names(figures)
    images, failed = render_figures(analysis, names, dpi, progress or (lambda _name: None),
                                    jobs=jobs)
    groups = group_warnings(analysis, [(f"figure {k}", f"could not be drawn: {v}")
                                       for k, v in failed.items()])
    figs: dict[str, list[str]] = {}
    for name, png in images.items():
        figs.setdefault(FIGURE_CAPTIONS[name][0], []).append(_figure_html(name, png))
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    name = record_name(analysis)
    nav = "".join(f'<li><a href="#{sid}">{e(title)}</a></li>' for sid, title in SECTIONS.items())
    parts = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>relaytune report: {e(name)}</title>", f"<style>{CSS}</style>", "</head>",
        "<body>", (f"<header><h1>relaytune report</h1><p class='note'>{e(name)} · "
        f"relaytune {e(__version__)} · {e(stamp)}</p></header>"), f"<nav><ul>{nav}</ul></nav>",
    ]
    for sid, title in SECTIONS.items():
        parts.append(f'<section id="{sid}"><h2>{e(title)}</h2>')
        parts.append(SECTION_BUILDERS[sid](analysis, groups))
        parts.extend(figs.get(sid, []))
        parts.append("</section>")
    parts += ["</body>", "</html>", ""]
    return RenderedReport(html="\n".join(parts), images=images, warnings=groups)


def write_report(analysis: Analysis, path: str | os.PathLike[str], *,
                 png_dir: str | os.PathLike[str] | None = None,
                 figures: Sequence[str] | None = None, dpi: int = DPI,
                 progress: Callable[[str], None] | None = None,
                 jobs: int | None = None) -> Path:
    """Write the self-contained HTML report and its figures as PNG files (atomically).

    Parameters
    ----------
    analysis : Analysis
        From :func:`relaytune.reports.analyze_experiment`.
    path : path-like
        The HTML file to write (its directory must exist).
    png_dir : path-like, optional
        Directory for the PNGs (created); default ``<stem>_figures/`` beside the HTML.
    figures : sequence of str, optional
        Figures to include (default all), as for :func:`render_report`.
    dpi : int
        Resolution of the figures; default 150.
    progress, jobs
        As for :func:`render_report`.

    Returns
    -------
    Path
        The HTML file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.reports import analyze_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=40.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",), rules=("simc",))
    >>> out = write_report(a, pathlib.Path(tempfile.mkdtemp()) / "report.html", figures=("step",))
    >>> out.name, (out.parent / "report_figures" / "step.png").exists()
    ('report.html', True)
    """
    _check_target(path)  # before the work, not after
    page = render_report(analysis, figures=figures, dpi=dpi, progress=progress, jobs=jobs)
    return page.write(path, png_dir=png_dir)[0]
