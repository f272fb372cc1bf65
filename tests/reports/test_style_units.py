"""The palette survives greyscale; units are found where a recording keeps them; warnings group."""

from __future__ import annotations

import itertools

import pytest

from relaytune import _style
from relaytune.exceptions import InvalidParameterError
from relaytune.reports.units import parse_units, signal_units, with_units
from relaytune.reports.warning_groups import format_warnings, group_warnings
from relaytune.signals import Recording


def test_lightness_matches_the_cie_definition():
    # L* of black, white and the sRGB mid-grey #777777 (Y = 0.1845 -> L* = 50.03)
    assert _style.lightness("#000000") == pytest.approx(0.0, abs=1e-9)
    assert _style.lightness("#ffffff") == pytest.approx(100.0, abs=1e-9)
    assert _style.lightness("#777777") == pytest.approx(50.03, abs=0.02)


def test_method_styles_stay_apart_in_greyscale_and_by_dash():
    styles = list(_style.METHOD_STYLES.values())
    grey = sorted(_style.lightness(s["color"]) for s in styles)
    assert min(b - a for a, b in itertools.pairwise(grey)) >= 7.9
    # and far from the true plant (black) and the white page
    assert grey[0] - _style.lightness(_style.TRUE_STYLE["color"]) >= 20.0
    assert grey[-1] <= 80.0
    dashes = [s["ls"] for s in styles]
    assert len(set(dashes)) == len(dashes)
    assert all(d != "-" for d in dashes)  # solid is the true plant's alone


def test_every_identification_method_has_its_own_style():
    from relaytune.identification import METHODS

    for m in (*METHODS, "ml"):
        assert m in _style.METHOD_STYLES
    assert _style.style_for("auto = harmonic")["color"] == _style.METHOD_STYLES["auto"]["color"]
    assert _style.style_for("exact: FOPDT K=1")["ls"] == _style.METHOD_STYLES["exact"]["ls"]


def test_new_figure_is_page_wide_at_150_dpi_and_unknown_to_pyplot():
    import matplotlib.pyplot as plt

    plt.close("all")
    fig = _style.new_figure("wide")
    assert fig.dpi == 150
    assert round(fig.get_size_inches()[0] * fig.dpi) == 1200
    assert plt.get_fignums() == []


def test_units_from_overrides_sidecar_and_headers():
    t, y = [0.0, 1.0, 2.0], [0.0, 1.0, 0.0]
    bare = Recording(t=t, y=y)
    assert signal_units(bare) == {"t": "s", "y": None, "u": None}
    side = Recording(t=t, y=y, metadata={"units": {"y": "V", "u": "V"}})
    assert signal_units(side) == {"t": "s", "y": "V", "u": "V"}
    head = Recording(t=t, y=y, metadata={"read": {"columns": {"t": "time (s)", "y": "T_oven [°C]",
                                                             "u": "power (%)"}}})
    assert signal_units(head) == {"t": "s", "y": "°C", "u": "%"}
    # the caller wins over the sidecar, which wins over the headers
    both = Recording(t=t, y=y, metadata={"units": {"y": "K"}, "read": head.metadata["read"]})
    assert signal_units(both, {"u": "W"}) == {"t": "s", "y": "K", "u": "W"}
    assert dict(with_units(bare, {"y": "mm"}).metadata)["units"] == {"y": "mm"}


@pytest.mark.parametrize(("text", "needle"), [
    ("t=ms", "time is always s"), ("y", "like 'y=°C,u=%'"), ("y=", "short unit"),
    ("y=$x$", "short unit"), ("u=" + "m" * 30, "short unit"),
])
def test_bad_units_are_refused_with_the_option_named(text, needle):
    with pytest.raises(InvalidParameterError, match="units") as err:
        parse_units(text)
    assert needle in str(err.value)


def test_warnings_group_by_message_with_every_source_in_order():
    class A:
        warnings = ("identification harmonic: poor fit", "limit cycle: noisy",
                    "identification auto: poor fit", "identification ml: poor fit",
                    "tuning zn: aggressive")

    groups = group_warnings(A(), [("figure bode", "could not be drawn")])
    assert [(g.number, g.message, g.sources) for g in groups] == [
        (1, "poor fit", ("identification harmonic", "identification auto", "identification ml")),
        (2, "noisy", ("limit cycle",)), (3, "aggressive", ("tuning zn",)),
        (4, "could not be drawn", ("figure bode",))]
    text = format_warnings(groups)
    assert text.splitlines()[0] == "4 warnings:"
    assert text.count("poor fit") == 1
