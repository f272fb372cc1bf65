"""The report page's building blocks: escaping, number formatting, tables, the style sheet.

Numbers are shown to 4 significant digits (:func:`fmt`; the JSON keeps full precision),
model specs with their numbers shortened the same way (:func:`short_spec`; the full spec
in the element's ``title``). Tables sit in a ``div.table-wrap`` that scrolls sideways
inside the page on a narrow screen, and long text (reasons, notes) goes in a full-width
row under its table row, so that no column becomes a tall narrow strip.
"""

from __future__ import annotations

import html
import math
import re
from typing import Any

import numpy as np

__all__ = ["CSS", "code", "e", "fmt", "kv_table", "pm", "record_name", "short_spec", "table"]

#: the page's style sheet: one column of at most 1200 px (the figures' width at 150 dpi)
CSS = """
*,*::before,*::after{box-sizing:border-box}
html{-webkit-text-size-adjust:100%}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;max-width:1240px;
padding:1em 20px;color:#222;line-height:1.45;overflow-wrap:anywhere}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #ccd;padding-bottom:.2em;margin-top:2em}
nav ul{list-style:none;padding:0;display:flex;flex-wrap:wrap;gap:.4em 1em}
section{max-width:100%}
.table-wrap{max-width:100%;overflow-x:auto;margin:.6em 0}
table{border-collapse:collapse;font-size:.86em;width:100%}
code.spec{overflow-wrap:normal}
th,td{border:1px solid #ccd;padding:.25em .45em;text-align:right;vertical-align:top;overflow-wrap:normal}
th{background:#eef}td.text,th.text{text-align:left}
tr.recommended>td{background:#efe;font-weight:600}tr.failed>td{color:#a00}
tr.detail>td{text-align:left;font-size:.92em;color:#444;background:#fafafa;font-weight:normal;
white-space:normal;overflow-wrap:anywhere}
tr.recommended+tr.detail>td{background:#f4fbf4}
code{font-size:.95em;overflow-wrap:anywhere}
figure{margin:1.2em 0}figure img{display:block;max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555;margin-top:.3em}
.note{color:#555;font-size:.9em}.warn{color:#8a5300}
a.wref{color:#8a5300;text-decoration:none;border-bottom:1px dotted #8a5300;margin-right:.3em}
p.box{background:#f4f8ff;border-left:4px solid #68c;padding:.6em 1em}
ol.warnings{list-style:none;padding-left:0}ol.warnings li{margin:.35em 0}ol.warnings .src{color:#555;font-size:.88em}
@media (max-width:600px){body{padding:.6em 10px}h1{font-size:1.3em}table{font-size:.8em}}
@media print{body{max-width:none}.table-wrap{overflow:visible}}
"""

_FLOAT = re.compile(r"(?<![A-Za-z_\d.])[-+]?(?:\d+\.\d*|\.\d+|\d+(?=[eE]))(?:[eE][-+]?\d+)?")


def e(value: Any) -> str:
    """HTML-escaped text of `value`."""
    return html.escape(str(value), quote=True)


def fmt(x: Any, digits: int = 4) -> str:
    """`x` to `digits` significant digits ('–' for None/NaN, '∞', 'yes'/'no'), escaped.

    Examples
    --------
    >>> fmt(5.000000014103572), fmt(123456.7), fmt(float("inf")), fmt(None)
    ('5', '1.235e+05', '∞', '–')
    """
    if x is None:
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return e(x)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    return f"{v:.{digits}g}"


def pm(value: float, sigma: float | None) -> str:
    """``value ± sigma`` (sigma to 2 digits), or the value alone when sigma is unknown."""
    if sigma is None or not math.isfinite(sigma):
        return fmt(value)
    # a narrow column may break before the ± (never inside a number)
    return f"{fmt(value)} ±\u00a0{fmt(sigma, 2)}"


def short_spec(spec: str, digits: int = 4) -> str:
    """A plant spec with every decimal number to `digits` significant digits.

    Examples
    --------
    >>> short_spec("sopdt:K=1,T1=5.000000014103572,D=0.9999999")
    'sopdt:K=1,T1=5,D=1'
    >>> short_spec("lags:K=1,T=0.1x3+0.001x5,D=0.8")
    'lags:K=1,T=0.1x3+0.001x5,D=0.8'
    """
    return _FLOAT.sub(lambda m: f"{float(m.group(0)):.{digits}g}", str(spec))


def code(spec: str) -> str:
    """``<code>`` of a shortened spec, the full one in its title.

    Examples
    --------
    >>> code("fopdt:K=1,T1=2.00000001,D=1")
    '<code class="spec" title="fopdt:K=1,T1=2.00000001,D=1">fopdt:K=1,<wbr>T1=2,<wbr>D=1</code>'
    """
    short = short_spec(spec)
    title = f' title="{e(spec)}"' if short != spec else ""
    # a long spec may break after a comma, never inside a parameter
    return f"<code class=\"spec\"{title}>{e(short).replace(',', ',<wbr>')}</code>"


def record_name(analysis: Any) -> str:
    """The file the analysed record was read from, else the analysis's source."""
    read = dict(analysis.recording.metadata).get("read")
    if isinstance(read, dict) and read.get("file"):
        return str(read["file"])
    return str(analysis.source)


def table(header: list[str], rows: list[list[str]], *, text_cols: tuple[int, ...] = (),
          row_classes: list[str] | None = None, details: list[str | None] | None = None,
          label: str = "") -> str:
    """An HTML table in a scrolling wrapper; `details[j]` (HTML) becomes a full-width row
    under row j. Cells are HTML already (escape them with :func:`e` / :func:`fmt`)."""

    def cell(tag: str, i: int, content: str) -> str:
        cls = ' class="text"' if i in text_cols else (' class="num"' if tag == "td" else "")
        return f"<{tag}{cls}>{content}</{tag}>"

    aria = f' aria-label="{e(label)}"' if label else ""
    out = [f'<div class="table-wrap"><table{aria}>',
           "<thead><tr>" + "".join(cell("th", i, e(h)) for i, h in enumerate(header)) + "</tr></thead>",
           "<tbody>"]
    for j, row in enumerate(rows):
        cls = row_classes[j] if row_classes and row_classes[j] else ""
        out.append((f'<tr class="{cls}">' if cls else "<tr>")
                   + "".join(cell("td", i, c) for i, c in enumerate(row)) + "</tr>")
        if details and details[j]:
            out.append(f'<tr class="detail"><td colspan="{len(header)}">{details[j]}</td></tr>')
    out.append("</tbody></table></div>")
    return "\n".join(out)


def kv_table(rows: list[tuple[str, str]], label: str = "") -> str:
    """A two-column quantity/value table (values are HTML)."""
    return table(["quantity", "value"], [[e(k), v] for k, v in rows], text_cols=(0, 1), label=label)
