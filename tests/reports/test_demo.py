"""The demo end to end: files, summary, and the identifications on the reference rig."""

from __future__ import annotations

import json

import pytest

from relaytune.identification import Identification
from relaytune.io import read_experiment
from relaytune.reports.figures import FIGURES


def test_demo_writes_report_data_and_figures(demo):
    res, _ = demo
    assert res.report.name == "report.html"
    assert res.report.stat().st_size > 10_000
    assert res.data.name == "run.csv"
    assert res.sidecar.suffix == ".json"
    meta = json.loads(res.sidecar.read_text(encoding="utf-8"))
    assert meta["plant"] == "circuit:R=10k*8,C=10u*8"
    assert meta["relay"]["amplitude"] == 9.0
    rec = read_experiment(res.data)
    assert rec.t.size == res.analysis.recording.t.size
    assert len(res.figures) == len(FIGURES)


def test_demo_noise_and_hysteresis_as_specified(demo):
    res, _ = demo
    lc = res.analysis.limit_cycle
    meta = json.loads(res.sidecar.read_text(encoding="utf-8"))
    sigma = meta["settings"]["noise_std"]
    assert sigma == pytest.approx(0.02 * lc.amplitude, rel=0.1)   # 2 % of the amplitude
    assert meta["relay"]["hysteresis"] == pytest.approx(3.0 * sigma, rel=1e-12)
    assert lc.noise_std == pytest.approx(sigma, rel=0.15)


def test_demo_identifies_the_circuit_by_every_method(demo):
    a = demo[0].analysis
    assert list(a.identifications) == ["df", "exact", "harmonic", "fit", "auto", "ml"]
    for method in ("df", "exact", "harmonic", "fit", "auto"):
        assert isinstance(a.identifications[method], Identification)
    # the SOPDT models must reproduce the circuit's frequency response at the oscillation
    w = 2 * 3.141592653589793 / a.limit_cycle.period
    g_true = complex(a.true_plant.frequency_response(w))
    for method, tol in (("harmonic", 0.03), ("fit", 0.03), ("exact", 0.1)):
        # exact relations use the noisy peak, hence the looser bound (identification notes §0)
        g = complex(a.identifications[method].model.frequency_response(w))
        assert abs(g - g_true) / abs(g_true) < tol


def test_recommended_tuning_is_robust_on_the_true_circuit(demo):
    a = demo[0].analysis
    ev = a.true[a.recommended_rule]
    assert ev.margins.stable
    assert ev.ms < 1.8
    # and better-behaved than the Ziegler–Nichols baseline users have today
    assert ev.ms < a.true["zn-relay"].ms


def test_demo_summary_on_the_terminal(demo):
    res, text = demo
    assert "relaytune demo" in text
    assert "report:" in text
    for method in res.analysis.identifications:
        assert method in text
    assert "zn-relay" in text
    assert "recommended (*)" in text


def test_demo_refuses_a_file_as_out_dir(tmp_path):
    from relaytune.exceptions import InvalidParameterError
    from relaytune.reports import run_demo

    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InvalidParameterError, match="out_dir"):
        run_demo(f, progress=False)
