"""analyze_experiment against closed forms of the FOPDT relay loop and the tuning rules."""

from __future__ import annotations

import math

import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.identification import Identification
from relaytune.reports import BASELINE, Analysis, analyze_experiment
from relaytune.tuning import Tuning

K, T1, D, H = 1.0, 2.0, 1.0, 1.0
# exact ideal-relay limit cycle of an FOPDT (Majhi & Atherton; identification notes §1.2)
AMPLITUDE = K * H * (1.0 - math.exp(-D / T1))
PERIOD = 2.0 * T1 * math.log(2.0 * math.exp(D / T1) - 1.0)


def test_limit_cycle_matches_the_exact_fopdt_cycle(small_analysis):
    lc = small_analysis.limit_cycle
    assert lc.period == pytest.approx(PERIOD, rel=1e-4)
    assert lc.amplitude == pytest.approx(AMPLITUDE, rel=1e-3)


def test_exact_and_harmonic_recover_the_plant(small_analysis):
    for method in ("exact", "harmonic"):
        res = small_analysis.identifications[method]
        assert isinstance(res, Identification)
        assert res.parameters["T1"] == pytest.approx(T1, rel=2e-3)
        assert res.parameters["D"] == pytest.approx(D, rel=2e-3)


def test_df_keeps_its_documented_bias(small_analysis):
    # the DF formula underestimates T1 by ~17-19 % for T1/D >= 1 (identification notes, Table 1)
    t1 = small_analysis.identifications["df"].parameters["T1"]
    assert -0.25 < t1 / T1 - 1.0 < -0.1


def test_failed_method_is_recorded_not_raised(small_analysis):
    msg = small_analysis.identifications["df-thesis"]
    assert isinstance(msg, str)
    assert "df-thesis" in msg
    assert "SOPDT" in msg
    assert any(w.startswith("identification df-thesis: failed") for w in small_analysis.warnings)


def test_ml_is_a_model_or_a_clear_not_available_line(small_analysis):
    try:
        from relaytune.ml import identify_ml  # noqa: F401
    except ImportError:
        msg = small_analysis.identifications["ml"]
        assert isinstance(msg, str)
        assert msg.startswith("not available: ")
    else:
        assert isinstance(small_analysis.identifications["ml"], Identification)


def test_recommendation_is_auto_on_the_best_method(small_analysis):
    assert small_analysis.recommended_method == "harmonic"  # 'auto' was not run: next in order
    assert small_analysis.recommended_rule == "auto"
    tu = small_analysis.tuning
    assert tu.rule == "optimal"
    assert "Ms <=" in small_analysis.recommendation
    assert set(small_analysis.tunings) == {"auto", "simc", "zn", BASELINE}


def test_simc_gains_follow_skogestad(small_analysis):
    # SIMC PI for FOPDT, tau_c = D: kc = T1/(K (tau_c + D)), ti = min(T1, 4 (tau_c + D))
    tu = small_analysis.tunings["simc"]
    kc = T1 / (K * (D + D))
    assert tu.kp == pytest.approx(kc, rel=5e-3)
    assert tu.ki == pytest.approx(kc / min(T1, 8.0 * D), rel=5e-3)


def test_baseline_is_zn_from_the_classic_relay_estimate(small_analysis):
    # ZN PID from Ku = 4h/(pi a), Pu = period: kc = 0.6 Ku, ti = Pu/2, td = Pu/8
    ku = 4.0 * H / (math.pi * AMPLITUDE)
    tu = small_analysis.tunings[BASELINE]
    assert tu.kp == pytest.approx(0.6 * ku, rel=2e-3)
    assert tu.ki == pytest.approx(0.6 * ku / (PERIOD / 2.0), rel=2e-3)
    assert tu.kd == pytest.approx(0.6 * ku * PERIOD / 8.0, rel=2e-3)


def test_true_plant_checks_agree_with_the_model_when_the_model_is_exact(small_analysis):
    # the recommended model equals the plant to ~1e-6, so Ms on both must agree
    for rule, tu in small_analysis.successful_tunings().items():
        ev = small_analysis.true[rule]
        assert ev.ms == pytest.approx(tu.ms, rel=1e-3)
        assert ev.iae_load == pytest.approx(tu.metrics.iae_load, rel=1e-2)


def test_to_dict_is_json_ready(small_analysis):
    import json

    d = small_analysis.to_dict()
    text = json.dumps(d, allow_nan=True)
    assert d["recommended_method"] == "harmonic"
    assert d["identifications"]["df-thesis"]["error"].startswith("InvalidParameterError")
    assert "zn-relay" in text


def test_frozen(small_analysis):
    assert isinstance(small_analysis, Analysis)
    with pytest.raises(AttributeError):
        small_analysis.structure = "sopdt"


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "xopdt"}, "model"),
    ({"controller": "p"}, "controller"),
    ({"ms_target": 0.9}, "ms_target"),
    ({"gain": 0.0}, "gain"),
    ({"true_plant": "fopdt:K=1,T1=2,D=1"}, "true_plant"),
    ({"methods": ("magic",)}, "methods"),
    ({"methods": ()}, "methods"),
    ({"rules": ("best",)}, "rules"),
])
def test_bad_options_name_the_parameter(small_experiment, kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        analyze_experiment(small_experiment.to_recording(), **kwargs)


def test_bad_recording_type():
    with pytest.raises(InvalidParameterError, match="recording"):
        analyze_experiment(42)


def test_every_rule_is_tuned_or_explained(demo):
    res, _ = demo
    from relaytune.tuning import RULES

    for rule in (*RULES, BASELINE):
        tu = res.analysis.tunings[rule]
        assert isinstance(tu, (Tuning, str))
        if isinstance(tu, Tuning):
            assert tu.margins is not None
            assert tu.metrics is not None


def test_record_without_u_needs_the_relay_height(small_experiment):
    from relaytune.exceptions import InvalidParameterError
    from relaytune.signals import Recording

    rec = small_experiment.to_recording()
    yonly = Recording(t=rec.t, y=rec.y)
    with pytest.raises(InvalidParameterError, match="relay_height"):
        analyze_experiment(yonly, gain=1.0, methods=("exact",), rules=("simc",))
    a = analyze_experiment(yonly, gain=1.0, relay_height=H, methods=("exact", "harmonic"),
                           rules=("simc",))
    assert a.identification.parameters["T1"] == pytest.approx(T1, rel=1e-2)
    assert a.identifications["harmonic"].startswith("IdentificationError")  # needs u
    assert a.tunings[BASELINE].kp == pytest.approx(0.6 * 4 * H / (math.pi * AMPLITUDE), rel=5e-3)
