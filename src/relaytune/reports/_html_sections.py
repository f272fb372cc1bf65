"""The report page's sections, one function each, from an Analysis and its grouped warnings."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from relaytune._style import ratio_unit
from relaytune.identification import Identification
from relaytune.reports._fig_frequency import measured_point
from relaytune.reports._html_format import code, e, fmt, kv_table, pm, record_name, table
from relaytune.reports.analysis import BASELINE, Analysis, TrueEvaluation
from relaytune.reports.units import signal_units
from relaytune.reports.warning_groups import WarningGroup, sources_of
from relaytune.tuning import Tuning

__all__ = ["SECTION_BUILDERS"]

#: longest metadata value shown (characters); the sidecar has the rest
_META_CHARS = 400


def _rounded(obj: Any) -> Any:
    """`obj` (JSON-like) with every float to 4 significant digits, for display."""
    if isinstance(obj, float):
        return float(f"{obj:.4g}") if math.isfinite(obj) else obj
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_rounded(v) for v in obj]
    return obj


def _u(unit: str | None) -> str:
    return f" [{unit}]" if unit else ""


def _refs(groups: list[WarningGroup], stage: str) -> str:
    """Links to the warnings `stage` raised (``W2 W5``), or ''."""
    return " ".join(f'<a class="wref" href="#{g.anchor}">W{g.number}</a>'
                    for g in sources_of(groups, stage))


def section_summary(a: Analysis, groups: list[WarningGroup]) -> str:
    lc = a.limit_cycle
    yu = signal_units(a.recording)["y"]
    tu = a.tunings.get(a.recommended_rule)
    if not a.reproduces_data:
        gains = ("No controller is recommended: the model does not reproduce the recorded cycles "
                 f"(misfit {fmt(100 * a.model_misfit)} %).")
    elif not isinstance(tu, Tuning):
        gains = "No tuning rule produced a controller."
    else:
        gains = (f"Recommended controller: rule {e(tu.rule)}, kp = {fmt(tu.kp)}, ki = {fmt(tu.ki)}, "
                 f"kd = {fmt(tu.kd)}.")
    warn = (f' <a href="#warnings">{len(groups)} warning{"s" if len(groups) != 1 else ""}</a>.'
            if groups else " No warnings.")
    return (f"<p>Relay experiment <b>{e(record_name(a))}</b>: limit cycle of period {fmt(lc.period)} s and "
            f"amplitude {fmt(lc.amplitude)}{e(' ' + yu) if yu else ''} ({lc.cycles_used} cycles). "
            f"Model ({e(a.structure.upper())}, method {e(a.recommended_method)}): "
            f"{code(a.model.spec)}. {gains}{warn}</p>")


def section_data(a: Analysis, groups: list[WarningGroup]) -> str:
    rec = a.recording
    units = signal_units(rec)
    dt = float(np.median(np.diff(rec.t))) if rec.t.size > 1 else math.nan
    meta = dict(rec.metadata)
    signals = ", ".join(n for n in ("t", "y", "u", "r", "y_true") if getattr(rec, n, None) is not None)
    shown = ", ".join(f"{k} [{v}]" for k, v in units.items() if v)
    unknown = [k for k in ("y", "u") if not units[k]]
    if unknown:
        shown += (f"; {', '.join(unknown)} not recorded (figures say a.u.; give them with "
                  "--units y=°C,u=% or a sidecar \"units\")")
    rows = [("file", e(record_name(a))), ("source", e(meta.get("source", a.source))),
            ("samples", fmt(rec.t.size, 12)),
            ("sample interval dt [s]", fmt(dt)), ("duration [s]", fmt(float(rec.t[-1] - rec.t[0]))),
            ("signals", e(signals)), ("units", e(shown))]
    for key in ("plant", "relay", "settings"):
        if key in meta:
            text = json.dumps(_rounded(meta[key]), default=str, ensure_ascii=False)
            if len(text) > _META_CHARS:
                text = text[:_META_CHARS] + " …"
            rows.append((f"metadata: {key}", f"<code>{e(text)}</code>"))
    if a.true_plant is not None:
        rows.append(("true plant (given)", code(a.true_plant.spec)))
    return kv_table(rows, "data")


def section_limit_cycle(a: Analysis, groups: list[WarningGroup]) -> str:
    lc = a.limit_cycle
    units = signal_units(a.recording)
    yu, uu = _u(units["y"]), _u(units["u"])
    p = measured_point(a)
    rows = [("period [s]", pm(lc.period, lc.period_std)),
            ("half period high / low [s]", f"{fmt(lc.half_period_high)} / {fmt(lc.half_period_low)}"),
            (f"amplitude a (folded peak){yu}", pm(lc.amplitude, lc.amplitude_std)),
            (f"amplitude of the fundamental |Y1|{yu}", fmt(lc.amplitude_fourier)),
            (f"y max / min / mean{yu}", f"{fmt(lc.y_max)} / {fmt(lc.y_min)} / {fmt(lc.y_mean)}"),
            (f"relay height h / bias{uu}", f"{fmt(lc.relay_amplitude)} / {fmt(lc.relay_bias)}"),
            (f"hysteresis ε (effective){yu}", fmt(lc.hysteresis)),
            (f"noise std{yu}", fmt(lc.noise_std)),
            ("time from switch to peak [s]", fmt(lc.time_to_peak)),
            ("cycles used / found", f"{lc.cycles_used} / {lc.cycles_total}"),
            ("settled at [s]", fmt(lc.settled_at)),
            ("−1/N(a), describing function", (f"{fmt(p.real)} {'+' if p.imag >= 0 else '−'} "
                                              f"{fmt(abs(p.imag))}j")),
            ("warnings", _refs(groups, "limit cycle") or "none")]
    u1 = abs(lc.harmonics[0].U) if lc.harmonics else math.nan
    harm = [[str(h.k), fmt(h.omega), fmt(abs(h.U) / u1, 3), fmt(abs(h.G)),
             fmt(math.degrees(math.atan2(h.G.imag, h.G.real)))]
            for h in lc.harmonics if math.isfinite(abs(h.G))]
    out = kv_table(rows, "limit cycle")
    if harm:
        gu = ratio_unit(units["y"], units["u"]) if units["y"] and units["u"] else None
        out += "<p class='note'>Harmonics of the recorded cycle, G(jkω) = Y<sub>k</sub>/U<sub>k</sub>:</p>"
        out += table(["k", "ω [rad/s]", "|U_k|/|U_1|", f"|G|{_u(gu)}", "phase [°]"], harm,
                     label="harmonics")
        out += ("<p class='note'>Where the relay hardly excites a harmonic (|U_k|/|U_1| small: the even "
                "ones of a symmetric relay) its G is noise; the figures leave those out.</p>")
    return out


def section_identification(a: Analysis, groups: list[WarningGroup]) -> str:
    header = ["method", "used", "model", "K", "T1 [s]", "D [s]", "T2 [s]", "gain from", "residual",
              "Ku model", "Pu model [s]", "warnings"]
    rows: list[list[str]] = []
    classes: list[str] = []
    details: list[str | None] = []
    for key, res in a.identifications.items():
        refs = _refs(groups, f"identification {key}")
        if isinstance(res, Identification):
            p, u = res.parameters, res.uncertainty
            rows.append([e(key), e(res.method), code(res.model.spec),
                         *[pm(p[n], u.get(n)) if n in p else "–" for n in ("K", "T1", "D", "T2")],
                         e(res.gain_source), fmt(res.residual), fmt(res.ultimate.ku_model),
                         fmt(res.ultimate.pu_model), refs or "–"])
            classes.append("recommended" if key == a.recommended_method else "")
            details.append(f"<b>{e(key)}</b>: {e(res.reason)}")
        else:
            rows.append([e(key)] + ["–"] * (len(header) - 2) + [refs or "–"])
            classes.append("failed")
            details.append(f"<b>{e(key)}</b> failed: {e(res)}")
    up = a.identification.ultimate
    return (table(header, rows, text_cols=(0, 1, 2, 7, 11), row_classes=classes, details=details,
                  label="identification")
            + "<p class='note'>Values ± one standard uncertainty (1 σ) where the method can assess it. "
            f"Classic relay estimate of the ultimate point: Ku = 4h/(πa) = {fmt(up.ku_relay)}, "
            f"Pu = {fmt(up.pu_relay)} s.</p>"
            f"<p class='box'>Tunings use method <b>{e(a.recommended_method)}</b>: "
            f"{e(a.identification_reason)}</p>")


def _gain_units(a: Analysis) -> tuple[str, str, str]:
    units = signal_units(a.recording)
    y, u = units["y"], units["u"]
    if y and u:
        return f" [{u}/{y}]", f" [{u}/({y}·s)]", f" [{u}·s/{y}]"
    return "", " [1/s]", " [s]"


def _stated(tu: Tuning) -> str:
    return f"{e(tu.form)}: " + ", ".join(f"{e(k)}={fmt(v)}" for k, v in tu.stated.items())


def section_tuning(a: Analysis, groups: list[WarningGroup]) -> str:
    kp_u, ki_u, kd_u = _gain_units(a)
    header = ["rule", f"kp{kp_u}", f"ki{ki_u}", f"kd{kd_u}", "tf [s]", "Ms", "GM",
              "PM [°]", "IAE load", "overshoot [%]", "settling [s]"]
    truth = a.true_plant is not None
    if truth:
        header += ["Ms true", "IAE load true"]
    header.append("warnings")
    rows: list[list[str]] = []
    classes: list[str] = []
    details: list[str | None] = []
    for rule, tu in a.tunings.items():
        name = rule if not isinstance(tu, Tuning) or tu.rule == rule else f"{rule} → {tu.rule}"
        refs = " ".join(x for x in (_refs(groups, f"tuning {rule}"), _refs(groups, f"true plant {rule}"))
                        if x)
        if not isinstance(tu, Tuning):
            rows.append([e(name)] + ["–"] * (len(header) - 2) + [refs or "–"])
            classes.append("failed")
            details.append(f"<b>{e(rule)}</b> failed: {e(tu)}")
            continue
        m, mt = tu.margins, tu.metrics
        row = [e(name), fmt(tu.kp), fmt(tu.ki), fmt(tu.kd), fmt(tu.tf),
               fmt(m.ms if m else None), fmt(m.gm if m else None), fmt(m.pm if m else None),
               fmt(mt.iae_load if mt else None), fmt(100 * mt.overshoot if mt else None, 3),
               fmt(mt.settling_time if mt else None)]
        if truth:
            ev = a.true.get(rule)
            row += [fmt(ev.ms), fmt(ev.iae_load)] if isinstance(ev, TrueEvaluation) else ["–", "–"]
        row.append(refs or "–")
        rows.append(row)
        classes.append("recommended" if rule == a.recommended_rule else "")
        reason = tu.reason if rule in ("auto", BASELINE) else tu.source
        notes = "".join(f"; {e(n)}" for n in tu.notes)
        details.append(f"<b>{e(name)}</b> ({_stated(tu)}): {e(reason)}{notes}")
    note = ("<p class='note'>kp, ki, kd are always the parallel-form gains, "
            "C(s) = kp + ki/s + kd·s/(tf·s + 1); the row under each gives the rule's own form "
            "(ideal kc, ti, td or series), its source and reason. Ms, GM, PM "
            "and the closed-loop metrics are predicted on the identified model "
            f"{code(a.model.spec)} (unit set-point and load steps)"
            + ("; 'true' columns are the same controller on the true plant." if truth else ".")
            + f" '{BASELINE}' is Ziegler–Nichols from the classic relay estimate Ku = 4h/(π√(a²−ε²)), "
            "Pu = period: the baseline of today's autotuners.</p>")
    return table(header, rows, text_cols=(0, len(header) - 1), row_classes=classes,
                 details=details, label="tuning") + note


def section_recommendation(a: Analysis, groups: list[WarningGroup]) -> str:
    tu = a.tunings.get(a.recommended_rule)
    out = f"<p class='box'>{e(a.recommendation)}</p>"
    if isinstance(tu, Tuning) and a.reproduces_data:
        kp_u, ki_u, kd_u = _gain_units(a)
        rows = [("controller", e(tu.controller.upper())), ("rule", e(tu.rule)),
                (f"kp (parallel){kp_u}", fmt(tu.kp)), (f"ki (parallel){ki_u}", fmt(tu.ki)),
                (f"kd (parallel){kd_u}", fmt(tu.kd)), ("derivative filter tf [s]", fmt(tu.tf)),
                ("ideal form kc (1 + 1/(ti s) + td s)",
                 ", ".join(f"{k}={fmt(v)}" for k, v in tu.forms.ideal.to_dict().items())),
                ("series form", "complex zeros: none" if tu.forms.series is None else
                 ", ".join(f"{k}={fmt(v)}" for k, v in tu.forms.series.to_dict().items())),
                ("predicted Ms on the model", fmt(tu.ms))]
        ev = a.true.get(a.recommended_rule)
        if isinstance(ev, TrueEvaluation):
            rows.append(("Ms on the true plant", fmt(ev.ms)))
            rows.append(("load IAE on the true plant", fmt(ev.iae_load)))
        out += kv_table(rows, "recommendation")
        out += "<p class='note'>Full precision of every number: <code>relaytune report --json</code>.</p>"
    return out


def section_warnings(a: Analysis, groups: list[WarningGroup]) -> str:
    if not groups:
        return "<p>No warnings.</p>"
    items = "".join(
        f'<li id="{g.anchor}" class="warn"><b>W{g.number}</b> {e(g.message)} '
        f'<span class="src">(from {e(", ".join(g.sources))})</span></li>' for g in groups)
    return (f"<p class='note'>Each distinct warning once, with the stages that raised it.</p>"
            f'<ol class="warnings">{items}</ol>')


#: section id -> builder(analysis, warning groups) -> HTML
SECTION_BUILDERS = {
    "summary": section_summary,
    "data": section_data,
    "limit-cycle": section_limit_cycle,
    "identification": section_identification,
    "tuning": section_tuning,
    "recommendation": section_recommendation,
    "warnings": section_warnings,
}
