"""Tuning rules against the published formulas, computed here by hand."""

from __future__ import annotations

import math

import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, LagCascade
from relaytune.tuning import RULES, tune_from_ultimate, tune_pid, ultimate_from_relay


def _ideal(t):
    return t.forms.ideal.kc, t.forms.ideal.ti, t.forms.ideal.td


def test_simc_fopdt_skogestad_example():
    # Skogestad (2003) eq. (20)-(21), g = e^{-s}/(s+1), tau_c = theta = 1:
    # Kc = tau1/(k (tau_c + theta)) = 0.5, tau_I = min(tau1, 4 (tau_c + theta)) = 1
    t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi",
                 evaluate=False)
    assert (t.kp, t.ki, t.kd) == pytest.approx((0.5, 0.5, 0.0))
    # lag-dominant: g = e^{-s}/(10 s + 1): Kc = 10/2 = 5, tau_I = min(10, 8) = 8
    t = tune_pid(FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0), "simc", controller="pi",
                 evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((5.0, 8.0))


def test_simc_fopdt_pid_is_pi_with_note():
    t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", evaluate=False)
    assert t.kd == 0.0
    assert "PI" in t.notes[0]


def test_simc_sopdt_series_pid():
    # Skogestad (2003) eq. (27): k=2, tau1=5, tau2=1, theta=1, tau_c=1 ->
    # series Kc = 5/(2*2) = 1.25, tau_I = min(5, 8) = 5, tau_D = tau2 = 1
    t = tune_pid(SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0), "simc",
                 evaluate=False)
    assert t.form == "series"
    assert (t.stated["kc"], t.stated["ti"], t.stated["td"]) == pytest.approx((1.25, 5.0, 1.0))
    # ideal: kc (1 + td/ti) = 1.5, ti + td = 6, ti td/(ti + td) = 5/6
    assert _ideal(t) == pytest.approx((1.5, 6.0, 5.0 / 6.0))
    assert t.tf == pytest.approx(5.0 / 6.0 / 10.0)


def test_simc_integrating_and_half_rule():
    # integrating k' = 0.5, theta = 2: Kc = 1/(k'(tau_c + theta)) = 0.5, tau_I = 16
    t = tune_pid(IPDT(gain=0.5, dead_time=2.0), "simc", controller="pi", evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((0.5, 16.0))
    # IFOPDT k'=1, T2=1, theta=1 as PI: half rule theta' = 1.5 -> Kc = 1/3, tau_I = 12
    t = tune_pid(IFOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi",
                 evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((1.0 / 3.0, 12.0))
    # SOPDT PI by the half rule: tau = 5 + 0.5, theta = 1.5 -> Kc = 5.5/(2*3), tau_I = 5.5
    t = tune_pid(SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0), "simc",
                 controller="pi", evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((5.5 / 6.0, 5.5))


def test_simc_improved():
    # Grimholt & Skogestad (2018): tau1 -> tau1 + theta/3; PID adds tau_D = theta/3 (series)
    t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc-improved",
                 evaluate=False)
    assert (t.stated["kc"], t.stated["ti"], t.stated["td"]) == pytest.approx(
        ((4 / 3) / 2, 4 / 3, 1 / 3))


def test_amigo_fopdt_pi_and_pid():
    m = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)
    # PI: Kc = 0.15/K + (0.35 - LT/(L+T)^2) T/(K L) = 0.25, Ti = 0.35 L + 13 L T^2/(T^2+12LT+7L^2) = 1
    assert _ideal(tune_pid(m, "amigo", controller="pi", evaluate=False))[:2] == pytest.approx(
        (0.25, 1.0))
    # PID: Kc = (0.2 + 0.45 T/L)/K = 0.65, Ti = L(0.4L+0.8T)/(L+0.1T) = 1.2/1.1, Td = 0.5LT/(0.3L+T)
    assert _ideal(tune_pid(m, "amigo", evaluate=False)) == pytest.approx(
        (0.65, 1.2 / 1.1, 0.5 / 1.3))


def test_amigo_integrating_is_the_lag_limit():
    # a second algorithm: the FOPDT formula with T -> inf and K/T = k
    big = 1e7
    ipdt = _ideal(tune_pid(IPDT(gain=0.5, dead_time=2.0), "amigo", evaluate=False))
    lim = _ideal(tune_pid(FOPDT(gain=0.5 * big, time_constant=big, dead_time=2.0), "amigo",
                          evaluate=False))
    assert ipdt == pytest.approx(lim, rel=1e-5)
    assert ipdt == pytest.approx((0.45, 16.0, 1.0))


def test_imc_and_lambda_and_cohen_coon():
    m = FOPDT(gain=2.0, time_constant=4.0, dead_time=1.0)
    # Rivera et al. (1986) PID: Kc = (2T+L)/(K(2 lam+L)) = 9/6, Ti = T + L/2, Td = TL/(2T+L)
    t = tune_pid(m, "imc", closed_loop_time=1.0, evaluate=False)
    assert _ideal(t) == pytest.approx((1.5, 4.5, 4.0 / 9.0))
    # improved PI: Kc = (2T+L)/(2 K lam) = 9/4
    t = tune_pid(m, "imc", controller="pi", closed_loop_time=1.0, evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((2.25, 4.5))
    # lambda PI: Kc = T/(K(lam+L)) = 4/(2*5), Ti = T
    t = tune_pid(m, "lambda", controller="pi", closed_loop_time=4.0, evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((0.4, 4.0))
    # Cohen & Coon (1953), K=1, T=2, L=1 (r = 0.5): Kc = (T/(KL))(4/3 + r/4),
    # Ti = L(32 + 6r)/(13 + 8r), Td = 4L/(11 + 2r)
    t = tune_pid(FOPDT(gain=1.0, time_constant=2.0, dead_time=1.0), "cohen-coon", evaluate=False)
    assert _ideal(t) == pytest.approx((2 * (4 / 3 + 0.125), 35 / 17, 1 / 3))
    t = tune_pid(FOPDT(gain=1.0, time_constant=2.0, dead_time=1.0), "cohen-coon",
                 controller="pi", evaluate=False)
    assert _ideal(t)[:2] == pytest.approx((2 * (0.9 + 0.5 / 12), 31.5 / 19))  # Ti = L(30+3r)/(9+20r)


def test_ultimate_rules_table():
    # Ziegler & Nichols (1942): 0.6 Ku, Pu/2, Pu/8
    t = tune_from_ultimate(2.0, 4.0, "zn", "pid")
    assert _ideal(t) == pytest.approx((1.2, 2.0, 0.5))
    assert _ideal(tune_from_ultimate(2.0, 4.0, "zn", "pi"))[:2] == pytest.approx((0.9, 4 / 1.2))
    assert tune_from_ultimate(2.0, 4.0, "zn", "p").ki == 0.0
    # Tyreus & Luyben (1992): Ku/2.2, 2.2 Pu, Pu/6.3
    assert _ideal(tune_from_ultimate(2.2, 1.0, "tl")) == pytest.approx((1.0, 2.2, 1 / 6.3))
    assert _ideal(tune_from_ultimate(2.0, 1.0, "pessen")) == pytest.approx((1.4, 0.4, 0.15))
    assert _ideal(tune_from_ultimate(1.0, 1.0, "no-overshoot")) == pytest.approx((0.2, 0.5, 0.33))


def test_zn_uses_exact_ultimate_point_of_model():
    # e^{-s}/(s+1): w180 solves atan(w) + w = pi -> w = 2.028758, Ku = sqrt(1 + w^2)
    w = 2.0287578381104345
    t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "zn", evaluate=False)
    assert t.kp == pytest.approx(0.6 * math.sqrt(1 + w * w), rel=1e-8)
    assert t.ki == pytest.approx(t.kp / (math.pi / w), rel=1e-8)


def test_reverse_acting_plant_negates_gains():
    pos = tune_pid(FOPDT(gain=2.0, time_constant=3.0, dead_time=1.0), "amigo", evaluate=False)
    neg = tune_pid(FOPDT(gain=-2.0, time_constant=3.0, dead_time=1.0), "amigo", evaluate=False)
    assert (neg.kp, neg.ki, neg.kd) == pytest.approx((-pos.kp, -pos.ki, -pos.kd))
    zn = tune_pid(FOPDT(gain=-2.0, time_constant=3.0, dead_time=1.0), "zn", evaluate=False)
    assert zn.kp < 0
    assert zn.ki < 0


def test_relay_describing_function_with_hysteresis():
    ku, pu = ultimate_from_relay(oscillation_amplitude=0.5, period=3.0, relay_amplitude=2.0)
    assert pu == 3.0
    assert ku == pytest.approx(8 / (math.pi * 0.5))
    ku, _ = ultimate_from_relay(oscillation_amplitude=0.5, period=3.0, relay_amplitude=2.0,
                                hysteresis=0.3)
    assert ku == pytest.approx(8 / (math.pi * 0.4))
    with pytest.raises(InvalidParameterError, match="`hysteresis`"):
        ultimate_from_relay(oscillation_amplitude=0.5, period=3.0, relay_amplitude=2.0,
                            hysteresis=0.5)


def test_rule_errors_name_the_problem():
    m = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)
    with pytest.raises(InvalidParameterError, match="`rule` must be one of"):
        tune_pid(m, "magic")
    with pytest.raises(InvalidParameterError, match="not defined by rule 'pessen'"):
        tune_pid(m, "pessen", controller="pi")
    with pytest.raises(InvalidParameterError, match="for an integrating `model`"):
        tune_pid(IPDT(gain=1.0, dead_time=1.0), "imc")
    with pytest.raises(InvalidParameterError, match="FOPDT, SOPDT, IPDT or IFOPDT"):
        tune_pid(LagCascade(gain=1.0, time_constants=(1.0, 1.0), dead_time=0.1), "simc")
    with pytest.raises(InvalidParameterError, match="dead time"):
        tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=0.0), "amigo")
    with pytest.raises(InvalidParameterError, match=r"`model` must be a relaytune Plant.*plant_from"):
        tune_pid(3.0, "simc")
    # a spec string is a plant description: the same tuning as the plant
    assert tune_pid("fopdt:K=1,T1=1,D=1", "simc", evaluate=False).kp == tune_pid(
        m, "simc", evaluate=False).kp
    with pytest.raises(InvalidParameterError, match="`ms_target` must be > 1"):
        tune_pid(m, "optimal", ms_target=0.9)
    with pytest.raises(InvalidParameterError, match="`ultimate_gain` must be non-zero"):
        tune_from_ultimate(0.0, 2.0)
    # a negative Ku is a reverse-acting process: the mirror of the direct-acting gains,
    # stable on the reverse plant whose ultimate point it is
    direct = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)
    ku, pu = direct.ultimate_point()
    a = tune_from_ultimate(ku, pu, "tl")
    b = tune_from_ultimate(-ku, pu, "tl", model=FOPDT(gain=-1.0, time_constant=1.0, dead_time=1.0))
    assert (b.kp, b.ki, b.kd) == (-a.kp, -a.ki, -a.kd)
    assert b.margins.stable
    assert set(RULES) >= {"auto", "optimal", "simc", "amigo", "zn", "tl", "cohen-coon"}
