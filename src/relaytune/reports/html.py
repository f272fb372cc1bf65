"""One self-contained HTML page for an :class:`~relaytune.reports.analysis.Analysis`.

The page has inline CSS, its figures embedded as base64 PNG ``data:`` URIs, no
scripts and no links to the network, so it can be mailed, archived or opened
offline. Every piece of text from data or results goes through
:func:`html.escape`. :func:`render_report` builds the page in memory (pure);
:func:`write_report` writes it and the same PNGs atomically.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from relaytune import __version__
from relaytune._validation import check_choice, check_int
from relaytune.exceptions import InvalidParameterError, RelayTuneError
from relaytune.identification import Identification
from relaytune.io import atomic_write_bytes, atomic_write_text
from relaytune.reports.analysis import BASELINE, Analysis, TrueEvaluation
from relaytune.reports.figures import FIGURES, measured_point
from relaytune.tuning import Tuning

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
    "data": ("data", "The recorded output y and relay output u."),
    "limit_cycle": ("limit-cycle", ("Measured limit cycle: used cycles shaded, switches marked, "
                    "and the folded (synchronously averaged) cycle.")),
    "waveforms": ("limit-cycle", ("The folded measured cycle with each identified model's exact "
                  "limit cycle under the same relay (and the true plant's, when known).")),
    "nyquist": ("identification", ("Nyquist plot of every identified model (and the true plant, "
                "when known), with the measured describing-function point -1/N(a) and the "
                "harmonics G(jkw) estimated from the recorded cycle.")),
    "bode": ("identification", "Bode plot of the models with the measured harmonics."),
    "step": ("identification", "Unit step responses of the plant and the models."),
    "closed_loop": ("tuning", "Setpoint and load-disturbance steps with the candidate tunings."),
}

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;max-width:1100px;
padding:1em 2em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #ccd;padding-bottom:.2em;margin-top:2em}
nav ul{list-style:none;padding:0;display:flex;flex-wrap:wrap;gap:1em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #ccd;padding:.25em .5em;text-align:right;vertical-align:top}
th{background:#eef}td.text,th.text{text-align:left}
tr.recommended{background:#efe;font-weight:600}tr.failed td{color:#a00}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555}
.note{color:#555;font-size:.9em}.warn{color:#8a5300}
p.box{background:#f4f8ff;border-left:4px solid #68c;padding:.6em 1em}
"""


@dataclass(frozen=True)
class RenderedReport:
    """The page and its figures, in memory.

    Attributes
    ----------
    html : str
        The complete page.
    images : dict
        figure name -> PNG bytes (the same bytes embedded in the page).
    """

    html: str
    images: dict[str, bytes]


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return _e(x)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "-∞"
    return f"{v:.{digits}g}"


def _pm(value: float, sigma: float | None) -> str:
    if sigma is None or not math.isfinite(sigma):
        return _fmt(value)
    return f"{_fmt(value)} ± {_fmt(sigma, 2)}"


def _table(header: list[str], rows: list[list[str]], *, text_cols: tuple[int, ...] = (),
           row_classes: list[str] | None = None) -> str:
    def cell(tag: str, i: int, content: str) -> str:
        cls = ' class="text"' if i in text_cols else ""
        return f"<{tag}{cls}>{content}</{tag}>"

    out = ["<table>", "<tr>" + "".join(cell("th", i, _e(h)) for i, h in enumerate(header)) + "</tr>"]
    for j, row in enumerate(rows):
        cls = f' class="{row_classes[j]}"' if row_classes and row_classes[j] else ""
        out.append(f"<tr{cls}>" + "".join(cell("td", i, c) for i, c in enumerate(row)) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _kv(rows: list[tuple[str, str]]) -> str:
    return _table(["quantity", "value"], [[_e(k), v] for k, v in rows], text_cols=(0, 1))


def _figure_html(name: str, png: bytes) -> str:
    caption = FIGURE_CAPTIONS.get(name, ("", name))[1]
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure id="fig-{_e(name)}"><img src="data:image/png;base64,{data}" '
            f'alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>')


def _figure_names(figures: Sequence[str] | None) -> tuple[str, ...]:
    if figures is None:
        return tuple(FIGURES)
    if isinstance(figures, str):
        figures = (figures,)
    return tuple(check_choice("figures", f, FIGURES) for f in figures)


def _render_images(analysis: Analysis, names: tuple[str, ...],
                   dpi: int) -> tuple[dict[str, bytes], dict[str, str]]:
    images: dict[str, bytes] = {}
    failed: dict[str, str] = {}
    for name in names:
        fn = FIGURES[name]
        try:
            fig = fn(analysis)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi)
            images[name] = buf.getvalue()
        # a figure must never cost the user the whole report
        except (RelayTuneError, ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
            failed[name] = f"{type(exc).__name__}: {exc}"
    return images, failed


def _section_data(a: Analysis) -> str:
    rec = a.recording
    dt = float(np.median(np.diff(rec.t))) if rec.t.size > 1 else math.nan
    meta = dict(rec.metadata)
    signals = ", ".join(n for n in ("t", "y", "u", "r", "y_true") if getattr(rec, n, None) is not None)
    rows = [("source", _e(a.source)), ("samples", _fmt(rec.t.size, 12)),
            ("sample interval dt [s]", _fmt(dt)),
            ("duration [s]", _fmt(float(rec.t[-1] - rec.t[0]))),
            ("signals", _e(signals))]
    for key in ("plant", "relay", "settings"):
        if key in meta:
            rows.append((f"metadata: {key}", f"<code>{_e(json.dumps(meta[key], default=str))[:600]}</code>"))
    if a.true_plant is not None:
        rows.append(("true plant (given)", f"<code>{_e(a.true_plant.spec)}</code>"))
    return _kv(rows)


def _section_limit_cycle(a: Analysis) -> str:
    lc = a.limit_cycle
    p = measured_point(a)
    rows = [("period [s]", _pm(lc.period, lc.period_std)),
            ("half period high / low [s]", f"{_fmt(lc.half_period_high)} / {_fmt(lc.half_period_low)}"),
            ("amplitude a (folded peak)", _pm(lc.amplitude, lc.amplitude_std)),
            ("amplitude of the fundamental |Y1|", _fmt(lc.amplitude_fourier)),
            ("y max / min / mean", f"{_fmt(lc.y_max)} / {_fmt(lc.y_min)} / {_fmt(lc.y_mean)}"),
            ("relay height h / bias", f"{_fmt(lc.relay_amplitude)} / {_fmt(lc.relay_bias)}"),
            ("hysteresis eps (effective)", _fmt(lc.hysteresis)),
            ("noise std", _fmt(lc.noise_std)),
            ("time from switch to peak [s]", _fmt(lc.time_to_peak)),
            ("cycles used / found", f"{lc.cycles_used} / {lc.cycles_total}"),
            ("settled at [s]", _fmt(lc.settled_at)),
            ("-1/N(a), describing function", (f"{_fmt(p.real)} {'+' if p.imag >= 0 else '-'} "
                                              f"{_fmt(abs(p.imag))}j"))]
    u1 = abs(lc.harmonics[0].U) if lc.harmonics else math.nan
    harm = [[str(h.k), _fmt(h.omega), _fmt(abs(h.U) / u1, 3), _fmt(abs(h.G)),
             _fmt(math.degrees(math.atan2(h.G.imag, h.G.real)))]
            for h in lc.harmonics if math.isfinite(abs(h.G))]
    out = _kv(rows)
    if harm:
        out += "<p class='note'>Harmonics of the recorded cycle, G(jkw) = Y<sub>k</sub>/U<sub>k</sub>:</p>"
        out += _table(["k", "w [rad/s]", "|U_k|/|U_1|", "|G|", "phase [deg]"], harm)
        out += ("<p class='note'>Where the relay hardly excites a harmonic (|U_k|/|U_1| small: the even "
                "ones of a symmetric relay) its G is noise; the figures leave those out.</p>")
    return out


def _section_identification(a: Analysis) -> str:
    header = ["method", "used", "model", "K", "T1", "D", "T2", "gain from", "residual",
              "Ku model", "Pu model [s]", "reason and warnings"]
    rows: list[list[str]] = []
    classes: list[str] = []
    for key, res in a.identifications.items():
        if isinstance(res, Identification):
            p, u = res.parameters, res.uncertainty
            notes = _e(res.reason) + "".join(f"<br><span class='warn'>⚠ {_e(w)}</span>" for w in res.warnings)
            rows.append([_e(key), _e(res.method), f"<code>{_e(res.model.spec)}</code>",
                         *[_pm(p[n], u.get(n)) if n in p else "–" for n in ("K", "T1", "D", "T2")],
                         _e(res.gain_source), _fmt(res.residual), _fmt(res.ultimate.ku_model),
                         _fmt(res.ultimate.pu_model), notes])
            classes.append("recommended" if key == a.recommended_method else "")
        else:
            rows.append([_e(key), "–", "–", "–", "–", "–", "–", "–", "–", "–", "–", _e(res)])
            classes.append("failed")
    up = a.identification.ultimate
    return (_table(header, rows, text_cols=(0, 1, 2, 7, 11), row_classes=classes)
            + "<p class='note'>Values ± one standard uncertainty (1 σ) where the method can assess it. "
            f"Classic relay estimate of the ultimate point: Ku = 4h/(πa) = {_fmt(up.ku_relay)}, "
            f"Pu = {_fmt(up.pu_relay)} s.</p>"
            f"<p class='box'>Tunings use method <b>{_e(a.recommended_method)}</b>: "
            f"{_e(a.identification_reason)}</p>")


def _stated(tu: Tuning) -> str:
    return f"{_e(tu.form)}: " + ", ".join(f"{_e(k)}={_fmt(v)}" for k, v in tu.stated.items())


def _section_tuning(a: Analysis) -> str:
    header = ["rule", "kp", "ki [1/s]", "kd [s]", "tf [s]", "stated form", "Ms", "GM", "PM [deg]",
              "IAE load", "overshoot [%]", "settling [s]"]
    truth = a.true_plant is not None
    if truth:
        header += ["Ms true", "IAE load true"]
    header.append("source / reason")
    rows: list[list[str]] = []
    classes: list[str] = []
    for rule, tu in a.tunings.items():
        name = rule if not isinstance(tu, Tuning) or tu.rule == rule else f"{rule} → {tu.rule}"
        if not isinstance(tu, Tuning):
            rows.append([_e(name)] + ["–"] * (len(header) - 2) + [_e(tu)])
            classes.append("failed")
            continue
        m, mt = tu.margins, tu.metrics
        row = [_e(name), _fmt(tu.kp), _fmt(tu.ki), _fmt(tu.kd), _fmt(tu.tf), _stated(tu),
               _fmt(m.ms if m else None), _fmt(m.gm if m else None), _fmt(m.pm if m else None),
               _fmt(mt.iae_load if mt else None), _fmt(100 * mt.overshoot if mt else None, 3),
               _fmt(mt.settling_time if mt else None)]
        if truth:
            ev = a.true.get(rule)
            if isinstance(ev, TrueEvaluation):
                row += [_fmt(ev.ms), _fmt(ev.iae_load)]
            else:
                row += ["–", _e(ev) if ev else "–"]
        reason = tu.reason if rule in ("auto", BASELINE) else tu.source
        row.append(_e(reason))
        rows.append(row)
        classes.append("recommended" if rule == a.recommended_rule else "")
    note = ("<p class='note'>kp, ki, kd are always the parallel-form gains, "
            "C(s) = kp + ki/s + kd·s/(tf·s + 1); 'stated form' gives the rule's own form. Ms, GM, PM "
            "and the closed-loop metrics are predicted on the identified model "
            f"<code>{_e(a.model.spec)}</code> (unit setpoint and load steps)"
            + ("; 'true' columns are the same controller on the true plant." if truth else ".")
            + f" '{BASELINE}' is Ziegler–Nichols from the classic relay estimate Ku = 4h/(π√(a²−ε²)), "
            "Pu = period: the baseline of today's autotuners.</p>")
    return _table(header, rows, text_cols=(0, 5, len(header) - 1), row_classes=classes) + note


def _section_recommendation(a: Analysis) -> str:
    tu = a.tunings.get(a.recommended_rule)
    out = f"<p class='box'>{_e(a.recommendation)}</p>"
    if isinstance(tu, Tuning):
        rows = [("controller", _e(tu.controller.upper())), ("rule", _e(tu.rule)),
                ("kp (parallel)", _fmt(tu.kp, 6)), ("ki [1/s] (parallel)", _fmt(tu.ki, 6)),
                ("kd [s] (parallel)", _fmt(tu.kd, 6)), ("derivative filter tf [s]", _fmt(tu.tf, 6)),
                ("ideal form kc (1 + 1/(ti s) + td s)",
                 ", ".join(f"{k}={_fmt(v, 6)}" for k, v in tu.forms.ideal.to_dict().items())),
                ("series form", "complex zeros: none" if tu.forms.series is None else
                 ", ".join(f"{k}={_fmt(v, 6)}" for k, v in tu.forms.series.to_dict().items())),
                ("predicted Ms on the model", _fmt(tu.ms))]
        ev = a.true.get(a.recommended_rule)
        if isinstance(ev, TrueEvaluation):
            rows.append(("Ms on the true plant", _fmt(ev.ms)))
            rows.append(("load IAE on the true plant", _fmt(ev.iae_load)))
        out += _kv(rows)
    return out


def _section_warnings(a: Analysis, failed_figures: dict[str, str]) -> str:
    items = list(a.warnings) + [f"figure {k} could not be drawn: {v}" for k, v in failed_figures.items()]
    if not items:
        return "<p>No warnings.</p>"
    return "<ul>" + "".join(f"<li class='warn'>{_e(w)}</li>" for w in items) + "</ul>"


def _summary(a: Analysis) -> str:
    lc = a.limit_cycle
    return (f"<p>Relay experiment <b>{_e(a.source)}</b>: limit cycle of period {_fmt(lc.period)} s and "
            f"amplitude {_fmt(lc.amplitude)} ({lc.cycles_used} cycles). Model "
            f"({_e(a.structure.upper())}, method {_e(a.recommended_method)}): "
            f"<code>{_e(a.model.spec)}</code>. " + _recommended_gains(a)
            + f" {len(a.warnings)} warning(s).</p>")


def _recommended_gains(a: Analysis) -> str:
    tu = a.tunings.get(a.recommended_rule)
    if not isinstance(tu, Tuning):
        return "No tuning rule produced a controller."
    return (f"Recommended controller: rule {_e(tu.rule)}, kp = {_fmt(tu.kp)}, ki = {_fmt(tu.ki)}, "
            f"kd = {_fmt(tu.kd)}.")


def render_report(analysis: Analysis, *, figures: Sequence[str] | None = None,
                  dpi: int = 90) -> RenderedReport:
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
        Resolution of the figures.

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
    >>> page = render_report(a)
    >>> page.html.startswith("<!DOCTYPE html>"), sorted(page.images)[:2]
    (True, ['bode', 'closed_loop'])
    """
    if not isinstance(analysis, Analysis):
        raise InvalidParameterError(
            f"`analysis` must be an Analysis from analyze_experiment(); got {type(analysis).__name__}."
        )
    dpi = check_int("dpi", dpi, minimum=20)
    images, failed = _render_images(analysis, _figure_names(figures), dpi)
    figs: dict[str, list[str]] = {}
    for name, png in images.items():
        figs.setdefault(FIGURE_CAPTIONS[name][0], []).append(_figure_html(name, png))
    bodies = {
        "summary": _summary(analysis),
        "data": _section_data(analysis),
        "limit-cycle": _section_limit_cycle(analysis),
        "identification": _section_identification(analysis),
        "tuning": _section_tuning(analysis),
        "recommendation": _section_recommendation(analysis),
        "warnings": _section_warnings(analysis, failed),
    }
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    nav = "".join(f'<li><a href="#{sid}">{_e(title)}</a></li>' for sid, title in SECTIONS.items())
    parts = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>relaytune report: {_e(analysis.source)}</title>", f"<style>{_CSS}</style>", "</head>",
        "<body>", (f"<header><h1>relaytune report</h1><p class='note'>{_e(analysis.source)} · "
        f"relaytune {_e(__version__)} · {_e(stamp)}</p></header>"), f"<nav><ul>{nav}</ul></nav>",
    ]
    for sid, title in SECTIONS.items():
        parts.append(f'<section id="{sid}"><h2>{_e(title)}</h2>')
        parts.append(bodies[sid])
        parts.extend(figs.get(sid, []))
        parts.append("</section>")
    parts += ["</body>", "</html>", ""]
    return RenderedReport(html="\n".join(parts), images=images)


def write_report(analysis: Analysis, path: str | os.PathLike[str], *,
                 png_dir: str | os.PathLike[str] | None = None,
                 figures: Sequence[str] | None = None, dpi: int = 90) -> Path:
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
        Resolution of the figures.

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
    >>> out = write_report(a, pathlib.Path(tempfile.mkdtemp()) / "report.html")
    >>> out.name, (out.parent / "report_figures" / "nyquist.png").exists()
    ('report.html', True)
    """
    path = Path(path)
    if path.is_dir():
        raise InvalidParameterError(f"`path` must be a file name for the HTML report; got a directory {path}.")
    if not path.parent.is_dir():
        raise InvalidParameterError(
            f"the directory of `path` does not exist: {path.parent}; create it or choose another path."
        )
    page = render_report(analysis, figures=figures, dpi=dpi)
    figdir = Path(png_dir) if png_dir is not None else path.with_name(f"{path.stem}_figures")
    figdir.mkdir(parents=True, exist_ok=True)
    for name, png in page.images.items():
        atomic_write_bytes(figdir / f"{name}.png", png)
    atomic_write_text(path, page.html)
    return path
