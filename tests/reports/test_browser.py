"""The report in a real browser: headless Chromium at 1280 px and 390 px wide.

Every section must fit the page width (no horizontal overflow of the page, a section, or
any element outside a table's own scrolling wrapper; at 1280 px no table may even need
to scroll), every image must load, and the console must stay silent (no errors, no
warnings, no network request). Each section is kept as a screenshot under
``test-artifacts/browser/<report>/<width>px/`` at the repository root (or under
``$RELAYTUNE_ARTIFACTS/browser``): CI keeps them as artefacts.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

import pytest

from relaytune.cli.main import main
from relaytune.reports import SECTIONS
from reports.chromium import Chromium, artifacts_root

pytestmark = pytest.mark.browser

#: viewport widths (CSS px): a laptop page and a phone
WIDTHS = (1280, 390)
ROOT = Path(__file__).resolve().parents[2]

#: measured in the page: overflow of the document, each section and each element
MEASURE = r"""
(async () => {
  await Promise.all([...document.images].map(i => i.decode().catch(() => null)));
  const vw = document.documentElement.clientWidth;
  const inScroller = el => { for (let p = el.parentElement; p; p = p.parentElement)
      { if (p.classList && p.classList.contains('table-wrap')) return true; } return false; };
  const wide = [];
  for (const el of document.body.querySelectorAll('*')) {
    const r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > vw + 0.5 && !inScroller(el)) {
      wide.push(`${el.tagName.toLowerCase()}.${el.className} right=${Math.round(r.right)}: ` +
                (el.textContent || '').trim().slice(0, 60));
    }
  }
  return {
    viewport: vw,
    page: {scroll: document.documentElement.scrollWidth, client: vw,
           bodyScroll: document.body.scrollWidth, bodyClient: document.body.clientWidth},
    sections: [...document.querySelectorAll('section')].map(s => {
      const r = s.getBoundingClientRect();
      return {id: s.id, scroll: s.scrollWidth, client: s.clientWidth,
              top: r.top + window.scrollY, height: r.height};
    }),
    tables: [...document.querySelectorAll('.table-wrap')].map(w => ({
      section: w.closest('section').id, label: w.querySelector('table').getAttribute('aria-label'),
      scroll: w.scrollWidth, client: w.clientWidth})),
    images: [...document.images].map(i => ({id: i.closest('figure').id, complete: i.complete,
      natural: i.naturalWidth, shown: i.getBoundingClientRect().width})),
    wide: wide.slice(0, 10),
    headerTop: document.querySelector('header').getBoundingClientRect().top + window.scrollY,
  };
})()
"""


def _artifacts(report: str) -> Path:
    out = artifacts_root() / "browser" / report
    shutil.rmtree(out, ignore_errors=True)
    return out


def check_in_browser(html: Path, name: str, tmp_path: Path) -> dict[int, dict]:
    """Render `html` at every width; assert the layout facts; keep screenshots; return measures."""
    shots = _artifacts(name)
    results = {}
    with Chromium(shutil.which("chromium"), tmp_path / "profile") as browser:
        for width in WIDTHS:
            page = browser.open_page(html.resolve().as_uri(), width)
            m = page.evaluate(MEASURE)
            results[width] = m
            (shots / f"{width}px").mkdir(parents=True, exist_ok=True)
            (shots / f"{width}px" / "measures.json").write_text(json.dumps(m, indent=1))
            page.screenshot(shots / f"{width}px" / "00-header.png", top=0,
                            height=m["sections"][0]["top"])
            for i, sec in enumerate(m["sections"], start=1):
                page.screenshot(shots / f"{width}px" / f"{i:02d}-{sec['id']}.png", top=sec["top"],
                                height=sec["height"])
            where = f"{name} at {width} px (screenshots: {shots / f'{width}px'})"
            assert [s["id"] for s in m["sections"]] == list(SECTIONS), where
            assert m["page"]["scroll"] <= m["page"]["client"], f"page overflows sideways: {where}"
            assert m["page"]["bodyScroll"] <= m["page"]["bodyClient"], f"body overflows: {where}"
            for s in m["sections"]:
                assert s["scroll"] <= s["client"], f"section {s['id']} overflows: {where}"
            assert m["wide"] == [], f"elements wider than the page: {m['wide']}; {where}"
            if width >= 1280:  # a laptop page shows every table whole
                for t in m["tables"]:
                    assert t["scroll"] <= t["client"], f"table {t['label']} needs scrolling: {where}"
            for img in m["images"]:
                assert img["complete"], f"image {img['id']} did not load: {where}"
                assert img["natural"] > 0, f"image {img['id']} is empty or broken: {where}"
                assert img["shown"] <= m["viewport"], where
            assert page.problems() == [], f"console/network: {page.problems()}; {where}"
    return results


def test_demo_report_renders_at_laptop_and_phone_width(demo, tmp_path):
    res = demo[0]
    m = check_in_browser(res.report, "demo", tmp_path)
    # every figure is on the page, shown at its natural 1200 px on the laptop page (no blur)
    assert sorted(i["id"] for i in m[1280]["images"]) == sorted(f"fig-{p.stem}" for p in res.figures)
    assert all(i["natural"] == 1200 and i["shown"] == 1200 for i in m[1280]["images"])
    # on the phone each image is scaled down to the column, not cut
    assert all(i["shown"] <= 390 for i in m[390]["images"])


def _readme_report_commands() -> list[list[str]]:
    """The README's report example: its `relaytune simulate` and first `relaytune report` lines."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Reports", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.DOTALL).group(1).replace("\\\n", " ")
    lines = [ln.split("  #")[0].strip() for ln in block.splitlines()]
    sim = next(ln for ln in lines if ln.startswith("relaytune simulate"))
    rep = next(ln for ln in lines if ln.startswith("relaytune report") and "--out report.html" in ln)
    return [shlex.split(sim)[1:], shlex.split(rep)[1:]]


def test_readme_report_example_renders_without_overflow(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    sim, rep = _readme_report_commands()
    assert main(sim) == 0
    assert main([*rep, "--no-progress"]) == 0
    capsys.readouterr()
    m = check_in_browser(tmp_path / "report.html", "readme-example", tmp_path)
    assert len(m[1280]["images"]) == len(list((tmp_path / "report_figures").glob("*.png")))


def test_the_checks_catch_overflow_a_broken_image_and_console_errors(tmp_path):
    # a page with each fault the report must never have: the detectors must see every one
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!DOCTYPE html><html><head><meta name='viewport' content='width=device-width'></head><body>"
        "<section id='a'><div style='width:2000px'>too wide</div></section>"
        "<section id='b'><figure id='fig-x'><img src='data:image/png;base64,AAAA' alt='x'></figure>"
        "</section><script>console.error('boom')</script></body></html>", encoding="utf-8")
    with Chromium(shutil.which("chromium"), tmp_path / "profile") as browser:
        page = browser.open_page(bad.as_uri(), 390)
        m = page.evaluate(MEASURE.replace("document.querySelector('header').getBoundingClientRect()"
                                          ".top", "0"))
        assert m["page"]["scroll"] > m["page"]["client"]
        assert any("too wide" in w for w in m["wide"])
        assert m["images"][0]["natural"] == 0
        assert "console.error: boom" in page.problems()
