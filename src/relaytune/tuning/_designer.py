"""How :func:`relaytune.tuning.tune_pid` turns a rule and a model into gains, predictions and
warnings (private: the public entry points are in :mod:`relaytune.tuning.api`).

:func:`design` computes the gains on the (already direct-acting) design model: 'auto' and
'optimal' by optimisation for the loop conditions, with SIMC as the fallback of 'auto' when it
meets the Ms target; the other rules by their formulas, on the model with the hold's ``h/2``
added to its dead time when a sample time is given. :func:`predict` evaluates the result on the
model as given, :func:`collect_warnings` says what must be known before use, and
:func:`with_suggestions` turns a rule's refusal into an error naming the rules that work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from relaytune.exceptions import NotApplicableError
from relaytune.plants import Plant
from relaytune.relay import PID
from relaytune.tuning._gains import RuleGains
from relaytune.tuning.auto import recommend_rule
from relaytune.tuning.closed_loop import ClosedLoopMetrics, evaluate_closed_loop, loop_horizon
from relaytune.tuning.conditions import GOALS, LoopConditions
from relaytune.tuning.design import assumed_dead_time, with_dead_time
from relaytune.tuning.forms import convert_gains
from relaytune.tuning.optimize import design_sample_time, least_ms, optimize_pid
from relaytune.tuning.robustness import Margins, robustness
from relaytune.tuning.rules import RULES
from relaytune.tuning.rules_model import model_rule_gains
from relaytune.tuning.rules_ultimate import ULTIMATE_RULES, ultimate_rule_gains
from relaytune.tuning.sampled import SampledPlant, noise_gain_from

__all__ = ["Design", "TargetError", "collect_warnings", "design_gains", "from_rule", "negated",
           "predict", "with_suggestions"]

#: stands in for "no model" where a rule's gains are built without one (never evaluated)
NO_MODEL: Any = None
#: rules whose time parameter (``tau_c``/``lambda``) lets them tune a delay-free model
TIME_PARAMETER_RULES = ("simc", "simc-improved", "imc", "lambda")


def stated(g: RuleGains) -> dict[str, float]:
    """The rule's gains in its own form."""
    return {"kc": g.kc, "ti": g.ti, "td": g.td}


@dataclass(frozen=True, slots=True)
class Design:
    """Gains designed on the (possibly mirrored) design model, before they are negated."""

    kp: float
    ki: float
    kd: float
    tf: float
    b: float
    form: str
    stated: dict[str, float]
    rule: str
    reason: str
    source: str
    notes: tuple[str, ...]
    warnings: tuple[str, ...]
    parameters: dict[str, float]
    ms_target: float | None
    design_model: Plant
    sample_time: float | None


def rule_gains(rule: str, design: Plant, controller: str, tau_c: float | None) -> RuleGains:
    """Gains of a model-based or ultimate-point rule on `design`."""
    if rule in ULTIMATE_RULES:
        ku, pu = design.ultimate_point()
        return ultimate_rule_gains(rule, ku, pu, controller)
    return model_rule_gains(rule, design, controller, tau_c)


def from_rule(g: RuleGains, rule: str, reason: str, design: Plant, controller: str,
              cond: LoopConditions, filter_ratio: float, notes: list[str],
              warnings: list[str], ms_target: float | None,
              model: Plant | None = None) -> Design:
    """A rule's gains as a :class:`Design`: ``tf`` raised to the sample time, and the
    setpoint weight chosen on `model` (the plant as it is, not `design` with the hold's
    delay added) when the goal asks for a bounded overshoot."""
    par = g.parallel()
    h = cond.sample_time
    tf = abs(convert_gains(par.kp, par.ki, par.kd).ideal.td) / filter_ratio if par.kd else 0.0
    if par.kd and h is not None and tf < h:
        notes.append(f"derivative filter tf = td/N = {tf:.4g} s raised to the sample time "
                     f"{h:.4g} s (a filter faster than the sampling filters nothing)")
        tf = h
    b = 1.0 if cond.setpoint_weight is None else cond.setpoint_weight
    if cond.goal != "load" and cond.setpoint_weight is None and par.ki:
        from relaytune.tuning.optimize import setpoint_weight_for

        pid = PID(kp=par.kp, ki=par.ki, kd=par.kd, tf=tf)
        found = setpoint_weight_for(design if model is None else model, pid, cond, filter_ratio)
        if found is None:
            warnings.append(
                f"goal {cond.goal!r}: no setpoint weight keeps the overshoot of rule {rule!r} "
                f"within {100 * (cond.overshoot_bound or 0):g} %; use rule 'auto', which "
                "detunes the gains to meet it")
            b = 0.0
        else:
            b = found
            notes.append(f"setpoint weight b = {b:.3g}: the largest that meets the goal's "
                         f"overshoot bound of {100 * (cond.overshoot_bound or 0):g} %")
    return Design(par.kp, par.ki, par.kd, tf, b, g.form, stated(g), rule, reason, g.source,
                  tuple(notes) + g.notes, tuple(warnings), dict(g.parameters), ms_target,
                  design, h)


def design_gains(model: Plant, rule: str, controller: str, ms_target: float,
                 tau_c: float | None, filter_ratio: float, cond: LoopConditions) -> Design:
    """Gains for `rule` on `model` (already direct-acting) under `cond`."""
    notes: list[str] = []
    warnings: list[str] = []
    h = cond.sample_time
    if rule in ("auto", "optimal"):
        extra, note = assumed_dead_time(model, h)
        design = model
        if extra:
            design = with_dead_time(model, model.dead_time + extra)
            warnings.append(note or "")
        choice = recommend_rule(design, controller=controller, ms_target=ms_target,
                                goal=cond.goal)
        bound = choice.model_ms if rule == "auto" else ms_target
        if rule == "auto":
            reason = choice.reason
        else:
            reason = f"{GOALS[cond.goal]}, by optimisation on the model under Ms <= {ms_target:g}"
        failure = ""
        try:
            res = optimize_pid(design, ms_max=bound, controller=controller,
                               filter_ratio=filter_ratio, conditions=cond)
        except NotApplicableError:
            failure = f"no stabilising controller with Ms <= {bound:.4g} was found"
        else:
            if res.success:
                if h is not None and res.sample_time is None:
                    notes.append(f"the sample time {h:g} s is below 1e-5 of the loop's horizon: "
                                 "designed as a continuous loop")
                elif h is not None:
                    notes.append(f"designed for the sampled loop at h = {h:g} s exactly (ZOH "
                                 "plant, discrete PID, derivative filter tf >= h)")
                return Design(res.kp, res.ki, res.kd, res.tf, res.setpoint_weight, "parallel",
                               {"kp": res.kp, "ki": res.ki, "kd": res.kd}, "optimal", reason,
                               "Ms-constrained IAE optimisation (MIGO-style, Åström, "
                               "Panagopoulos & Hägglund 1998)", (*notes, res.message),
                               tuple(warnings), {"ms_max": bound, "iae_model": res.iae},
                               ms_target, design, res.sample_time)
            failure = f"no local search met every constraint (Ms {res.ms:.3g} at best)"
        fb: Design | None = None
        fb_ms = math.inf
        if rule == "auto":
            # SIMC as the fallback, only if it meets the target on the model
            try:
                fb = design_gains(model, "simc", controller, ms_target, tau_c, filter_ratio, cond)
            except NotApplicableError:
                fb = None
            else:
                fb_ms = robustness(model, PID(kp=fb.kp, ki=fb.ki, kd=fb.kd, tf=fb.tf),
                                   sample_time=h).ms
        if fb is not None and fb_ms <= ms_target:
            warn = (f"the Ms-constrained optimisation failed ({failure}); SIMC is the fallback "
                    f"(Ms {fb_ms:.3g} on the model)")
            return replace(fb, reason=f"optimisation failed, SIMC fallback; {choice.reason}",
                           warnings=(*fb.warnings, warn), ms_target=ms_target)
        least = least_ms(design, controller=controller, filter_ratio=filter_ratio,
                         sample_time=h)
        others = [name for name, on in (
            ("`max_overshoot` (--max-overshoot)", cond.overshoot_bound is not None),
            ("the noise budget (less `noise_std`, wider `output_limits`)",
             cond.noise_std > 0 and cond.output_limits is not None)) if on]
        if least < bound and others:
            advice = (f"A controller with Ms = {least:.3g} exists, but not one that also meets "
                      f"the other constraints: relax {' or '.join(others)}, or raise "
                      "`ms_target` (--ms-target)")
        elif least < bound:
            advice = (f"A controller with Ms = {least:.3g} exists, but the search did not reach "
                      "it from its start: raise `ms_target` (--ms-target) or use a rule")
        elif least < ms_target:
            advice = (f"The most robust {controller.upper()} found has Ms = {least:.3g}, inside "
                      f"the {ms_target - bound:.2g} that 'auto' keeps for model error: use rule "
                      f"'optimal' (designs for the target itself) or raise `ms_target` "
                      f"(--ms-target) above {least + ms_target - bound:.3g}")
        else:
            advice = (f"The most robust {controller.upper()} found has Ms = {least:.3g}; raise "
                      "`ms_target` (--ms-target) above it")
        raise TargetError(
            f"rule {rule!r} found no controller for `model` {model.spec} with Ms <= "
            f"{ms_target:g}: {failure}"
            + ("" if rule == "optimal" else
               ("; the SIMC fallback has Ms = " + f"{fb_ms:.3g}" if fb is not None
                else "; the SIMC fallback does not apply to this model"))
            + f". {advice}."
        )
    design = model
    if h is not None:
        design = with_dead_time(model, model.dead_time + h / 2.0)
        notes.append(f"rule applied to the model with the hold's delay h/2 = {h / 2:.4g} s "
                     "added to its dead time")
    g = rule_gains(rule, design, controller, tau_c)
    if rule in ULTIMATE_RULES:
        ku, pu = g.parameters["ultimate_gain"], g.parameters["ultimate_period"]
        reason = (f"{RULES[rule]}, with the exact ultimate point of the model "
                  f"(Ku = {ku:.4g}, Pu = {pu:.4g} s)")
    else:
        reason = RULES[rule]
    return from_rule(g, rule, reason, design, controller, cond, filter_ratio, notes,
                     warnings, None, model)


def negated(d: Design) -> Design:
    stated = {k: (-v if k in ("kc", "kp", "ki", "kd") else v) for k, v in d.stated.items()}
    return replace(d, kp=-d.kp, ki=-d.ki, kd=-d.kd, stated=stated)


def predict(model: Plant, d: Design, cond: LoopConditions, evaluate: bool,
             ) -> tuple[Margins | None, ClosedLoopMetrics | None, float, float]:
    """Margins, metrics, noise in u and its share of the range, on `model` under `cond`."""
    pid = PID(kp=d.kp, ki=d.ki, kd=d.kd, tf=d.tf, setpoint_weight=d.b)
    margins = metrics = None
    if evaluate:
        h = d.sample_time if d.rule == "optimal" else design_sample_time(
            cond.sample_time, loop_horizon(model, pid))
        margins = robustness(model, pid, sample_time=h)
        sp, ld = cond.steps(model)
        metrics = evaluate_closed_loop(model, pid, setpoint_step=sp, load_step=ld,
                                       output_limits=cond.output_limits, sample_time=h,
                                       operating_input=cond.u_op)
    u_noise = share = math.nan
    if cond.noise_std > 0 and cond.sample_time is not None:
        u_noise = cond.noise_std * noise_gain_from(SampledPlant(model, cond.sample_time), pid)
        if cond.input_range is not None:
            share = u_noise / cond.input_range
    return margins, metrics, u_noise, share


def collect_warnings(d: Design, cond: LoopConditions, margins: Margins | None,
              metrics: ClosedLoopMetrics | None, u_noise: float, share: float) -> list[str]:
    out = list(d.warnings)
    if margins is not None and not margins.stable:
        out.append("the loop is UNSTABLE on the model: do not use these gains")
    elif margins is not None and d.ms_target is None and margins.ms > 2.0:
        out.append(f"Ms = {margins.ms:.3g} on the model (above 2: a small model error can make "
                   f"the loop oscillate); rule 'auto' meets an Ms target")
    if math.isfinite(share) and share > cond.noise_share * (1.0 + 1e-3):
        out.append(
            f"predicted noise in u: std {u_noise:.3g} = {100 * share:.3g} % of the actuator "
            f"range (above {100 * cond.noise_share:g} %) from measurement noise "
            f"{cond.noise_std:g}; use less derivative action (controller='pi' or a smaller "
            "`filter_ratio`) or filter the measurement")
    bound = cond.overshoot_bound
    if metrics is not None and metrics.stable and bound is not None and metrics.overshoot > bound * 1.001 + 1e-4:
        out.append(f"predicted set-point overshoot {100 * metrics.overshoot:.3g} % exceeds the "
                   f"goal's bound of {100 * bound:g} %")
    return out


class TargetError(NotApplicableError):
    """A target (Ms, overshoot, noise) no controller met: the advice is in the message."""


def with_suggestions(rule: str, err: NotApplicableError, model: Plant, controller: str,
             ms_target: float, tau_c: float | None, filter_ratio: float,
             cond: LoopConditions) -> NotApplicableError:
    """`err` with the rules that do work on `model` appended.

    Each rule is tried on the model; for 'auto' (an optimisation, seconds) only its
    preconditions are: a time scale and a stabilising starting controller.
    """
    from relaytune.tuning.optimize import _initial_gains

    if isinstance(err, TargetError):
        return NotApplicableError(str(err))
    works: list[str] = []
    # a time parameter to try for the rules that have one (none if not a valid time: the
    # rule's own check would refuse it as a bad `closed_loop_time`, not as inapplicable)
    slowest = 0.2 * model._slowest_time()
    probe = slowest if math.isfinite(slowest) and slowest > 0 else None
    if rule not in ("auto", "optimal") and controller != "p":
        try:
            extra, _ = assumed_dead_time(model, cond.sample_time)
            _initial_gains(with_dead_time(model, model.dead_time + extra), controller)
            works.append("'auto'")
        except NotApplicableError:
            pass
    for r in RULES:
        if r in (rule, "auto", "optimal"):
            continue
        try:
            design_gains(model, r, controller, ms_target, tau_c, filter_ratio, cond)
            works.append(repr(r))
        except NotApplicableError:
            if r in TIME_PARAMETER_RULES and tau_c is None and probe is not None:
                try:
                    design_gains(model, r, controller, ms_target, probe, filter_ratio, cond)
                    works.append(f"{r!r} with `closed_loop_time` (--closed-loop-time)")
                except NotApplicableError:
                    pass
    msg = str(err).rstrip(".")
    tail = (f"rules that work for this model: {', '.join(works)}." if works
            else f"no rule applies to this model as a {controller.upper()}.")
    return NotApplicableError(f"{msg}. {tail}")
