"""The report page: every section and figure, images embedded as PNG data URIs, nothing external."""

from __future__ import annotations

import base64
import html
import re
from html.parser import HTMLParser

import pytest

from relaytune.reports import SECTIONS, render_report, write_report
from relaytune.reports.figures import FIGURES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sections: list[str] = []
        self.headings: list[str] = []
        self.images: list[dict[str, str]] = []
        self.urls: list[str] = []
        self.tags: set[str] = set()
        self.stack: list[str] = []
        self.mismatched: list[str] = []
        self._in_h2 = False

    VOID = frozenset({"meta", "img", "br", "wbr", "hr", "link", "input"})

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if tag not in self.VOID:
            self.stack.append(tag)
        if tag == "section":
            self.sections.append(a.get("id", ""))
        if tag == "h2":
            self._in_h2 = True
            self.headings.append("")
        if tag == "img":
            self.images.append(a)
        for key in ("src", "href"):
            if key in a:
                self.urls.append(a[key] or "")

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.mismatched.append(tag)
        else:
            self.stack.pop()
        if tag == "h2":
            self._in_h2 = False

    def handle_data(self, data):
        if self._in_h2:
            self.headings[-1] += data


def _parse(text):
    p = _Collect()
    p.feed(text)
    p.close()
    return p


def test_report_has_every_section_in_order(demo):
    page = _parse(demo[0].report.read_text(encoding="utf-8"))
    assert page.mismatched == []  # every element closed, properly nested
    assert page.stack == []
    assert page.sections == list(SECTIONS)
    assert page.headings == list(SECTIONS.values())


def test_every_figure_is_an_embedded_png(demo):
    res = demo[0]
    page = _parse(res.report.read_text(encoding="utf-8"))
    assert len(page.images) == len(FIGURES)
    files = {p.stem: p.read_bytes() for p in res.figures}
    assert set(files) == set(FIGURES)
    for img in page.images:
        src = img["src"]
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert png[:8] == PNG_MAGIC
        assert png in files.values()  # the PNG written beside the page is the same image
        assert img.get("alt")


def test_nothing_external(demo):
    text = demo[0].report.read_text(encoding="utf-8")
    page = _parse(text)
    assert not [u for u in page.urls if u.startswith(("http:", "https:", "//"))]
    assert all(u.startswith(("data:", "#")) for u in page.urls)
    assert not page.tags & {"script", "link", "iframe", "object", "embed"}


def test_report_names_every_method_and_rule(demo):
    from relaytune.tuning import RULES

    res = demo[0]
    text = res.report.read_text(encoding="utf-8")
    for method in res.analysis.identifications:
        assert f'<td class="text">{method}</td>' in text
    for rule in RULES:
        assert f'<td class="text">{rule}' in text
    assert "Ms true" in text  # the true circuit is known in the demo


def test_text_is_escaped(small_experiment, tmp_path):
    from relaytune.reports import analyze_experiment
    from relaytune.signals import Recording

    rec = small_experiment.to_recording()
    evil = Recording(t=rec.t, y=rec.y, u=rec.u,
                     metadata={"source": '<script>alert("x")</script>', "plant": "<b>bold</b>"})
    a = analyze_experiment(evil, gain=1.0, methods=("exact",), rules=("simc",))
    page = render_report(a, figures=())  # tables only: the text is what is tested
    parsed = _parse(page.html)
    assert "script" not in parsed.tags
    assert "<b>bold" not in page.html
    assert "&lt;b&gt;bold&lt;/b&gt;" in page.html
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in page.html


def test_write_report_png_dir_and_errors(small_analysis, tmp_path):
    from relaytune.exceptions import InvalidParameterError

    out = write_report(small_analysis, tmp_path / "r.html", png_dir=tmp_path / "png",
                       figures=("nyquist",))
    assert out.exists()
    png = (tmp_path / "png" / "nyquist.png").read_bytes()
    assert png[:8] == PNG_MAGIC
    page = _parse(out.read_text(encoding="utf-8"))
    assert [i["src"] for i in page.images] == ["data:image/png;base64," + base64.b64encode(png).decode()]
    assert page.sections == list(SECTIONS)  # every section even with one figure
    with pytest.raises(InvalidParameterError, match="figures"):
        render_report(small_analysis, figures=("pie",))
    with pytest.raises(InvalidParameterError, match="directory"):
        write_report(small_analysis, tmp_path / "missing" / "r.html")
    with pytest.raises(InvalidParameterError, match="Analysis"):
        render_report("not an analysis")


def test_figures_are_150_dpi_pngs_of_the_page_width(demo):
    from relaytune._style import DPI

    for png in demo[0].figures:
        data = png.read_bytes()
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width == 1200  # 8 in at 150 dpi: the page's column, shown 1:1 at 1280 px
        assert 600 <= height <= 1800
        # the pHYs chunk records the resolution (pixels per metre)
        i = data.index(b"pHYs")
        ppm = int.from_bytes(data[i + 4:i + 8], "big")
        assert ppm == round(DPI / 0.0254)


def test_every_table_scrolls_inside_its_wrapper_and_reasons_get_full_rows(demo):
    text = demo[0].report.read_text(encoding="utf-8")
    tables = re.findall(r"<div class=\"table-wrap\"><table", text)
    assert len(tables) == text.count("<table")
    for block in re.findall(r"<table.*?</table>", text, re.DOTALL):
        header = len(re.findall(r"<th[ >]", block.split("</thead>")[0]))
        for span in re.findall(r'<tr class="detail"><td colspan="(\d+)"', block):
            assert int(span) == header
    # the tuning reasons are full rows, not a narrow column
    tuning = text.split('<section id="tuning">')[1].split("</section>")[0]
    assert tuning.count('<tr class="detail">') == len(demo[0].analysis.tunings)


def test_numbers_have_four_digits_and_specs_are_shortened(small_experiment):
    from relaytune.plants import parse_plant_spec
    from relaytune.reports import analyze_experiment

    plant = parse_plant_spec("fopdt:K=1.000000000003,T1=2.0000000141035,D=1")
    a = analyze_experiment(small_experiment.to_recording(), gain=1.0, true_plant=plant,
                           methods=("exact",), rules=("simc",))
    page = render_report(a, figures=())
    body = page.html.split("<body>")[1]
    text = re.sub(r'title="[^"]*"', "", body)  # full precision stays in tooltips (and the JSON)
    text = re.sub(r"<[^>]+>", " ", text)
    for num in re.findall(r"(?<![\w.])\d+\.\d+(?:e[-+]\d+)?", text):
        digits = num.split("e")[0].replace(".", "").lstrip("0")
        assert len(digits) <= 4, num
    assert ">fopdt:K=1,<wbr>T1=2,<wbr>D=1</code>" in body
    assert 'title="fopdt:K=1.000000000003,T1=2.0000000141035,D=1"' in body


def test_warnings_are_listed_once_with_their_sources(demo):
    res = demo[0]
    text = res.report.read_text(encoding="utf-8")
    groups = render_report(res.analysis, figures=()).warnings
    assert groups
    for g in groups:
        assert text.count(html.escape(g.message, quote=True)) == 1, g.message
        item = re.search(rf'<li id="{g.anchor}".*?</li>', text, re.DOTALL).group(0)
        for src in g.sources:
            assert html.escape(src) in item
    # every stage's warning is reachable from its table row
    for g in groups:
        assert f'href="#{g.anchor}"' in text or g.sources[0].startswith(("limit cycle", "figure"))


def test_units_given_reach_the_table_headers(small_experiment):
    from relaytune.reports import analyze_experiment
    from relaytune.reports.units import with_units

    rec = with_units(small_experiment.to_recording(), {"y": "°C", "u": "%"})
    a = analyze_experiment(rec, gain=1.0, methods=("exact",), rules=("simc",))
    page = render_report(a, figures=())
    assert "kp [%/°C]" in page.html
    assert "ki [%/(°C·s)]" in page.html
    assert "amplitude a (folded peak) [°C]" in page.html
