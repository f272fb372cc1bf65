"""Figures drawn in two processes: the same bytes as serially, and no figure lost to a child."""

from __future__ import annotations

import os
import sys

import pytest

from relaytune.reports import _render
from relaytune.reports._render import render_figures
from relaytune.reports.figures import FIGURES

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the forked drawing is used on Linux only")

NAMES = ("data", "limit_cycle", "nyquist", "step")


def test_two_processes_draw_the_serial_bytes(small_analysis):
    steps_1: list[str] = []
    steps_2: list[str] = []
    serial = render_figures(small_analysis, NAMES, 40, steps_1.append, jobs=1)
    forked = render_figures(small_analysis, NAMES, 40, steps_2.append, jobs=2)
    assert serial == forked
    assert list(serial[0]) == list(NAMES)
    assert sorted(steps_1) == sorted(steps_2) == sorted(f"figure {n}" for n in NAMES)


def test_a_child_that_dies_costs_no_figure(small_analysis, monkeypatch):
    parent = os.getpid()

    def dies_in_the_child(analysis):
        if os.getpid() != parent:
            os._exit(3)
        return FIGURES["step"](analysis)

    monkeypatch.setitem(FIGURES, "dies", dies_in_the_child)
    monkeypatch.setitem(_render.COST, "dies", 0.01)  # the cheapest: the child's share
    steps: list[str] = []
    images, failed = render_figures(small_analysis, ("nyquist", "dies"), 40, steps.append, jobs=2)
    assert sorted(images) == ["dies", "nyquist"]
    assert failed == {}
    assert images["dies"] == render_figures(small_analysis, ("step",), 40, steps.append,
                                            jobs=1)[0]["step"]


def test_a_figure_that_fails_in_the_child_is_reported_by_name(small_analysis, monkeypatch):
    def broken(analysis):
        raise ValueError("no data to draw")

    monkeypatch.setitem(FIGURES, "broken", broken)
    monkeypatch.setitem(_render.COST, "broken", 0.01)
    images, failed = render_figures(small_analysis, ("nyquist", "broken"), 40, lambda s: None,
                                    jobs=2)
    assert list(images) == ["nyquist"]
    assert failed == {"broken": "ValueError: no data to draw"}


def test_jobs_must_be_positive(small_analysis):
    from relaytune.exceptions import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="jobs"):
        render_figures(small_analysis, NAMES, 40, lambda s: None, jobs=0)
