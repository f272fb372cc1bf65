"""Public entry points: :func:`tune_pid` (from a model) and :func:`tune_from_ultimate`."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from relaytune._validation import check_choice, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.relay import PID
from relaytune.tuning._gains import RuleGains
from relaytune.tuning.auto import recommend_rule
from relaytune.tuning.closed_loop import ClosedLoopMetrics, evaluate_closed_loop, loop_horizon
from relaytune.tuning.conditions import GOALS, LoopConditions
from relaytune.tuning.design import (
    assumed_dead_time,
    mirrored,
    mirrored_conditions,
    with_dead_time,
)
from relaytune.tuning.forms import convert_gains
from relaytune.tuning.optimize import FILTER_RATIO, design_sample_time, least_ms, optimize_pid
from relaytune.tuning.result import Tuning
from relaytune.tuning.robustness import Margins, plant_sign, robustness
from relaytune.tuning.rules_model import model_rule_gains
from relaytune.tuning.rules_ultimate import ULTIMATE_RULES, ultimate_rule_gains
from relaytune.tuning.sampled import SampledPlant, noise_gain_from

__all__ = ["CONTROLLERS", "RULES", "tune_all", "tune_from_ultimate", "tune_pid"]

CONTROLLERS: tuple[str, ...] = ("p", "pi", "pid")

#: every rule name -> one line on what it is
RULES: dict[str, str] = {
    "auto": "recommended: Ms-constrained IAE optimisation on the model, SIMC as fallback",
    "optimal": "least load IAE subject to Ms <= ms_target, by optimisation on the model",
    "simc": "Skogestad (2003) SIMC, tau_c = L",
    "simc-improved": "Grimholt & Skogestad (2018) improved SIMC",
    "amigo": "Åström & Hägglund (2004) AMIGO",
    "imc": "Rivera, Morari & Skogestad (1986) IMC-PID",
    "lambda": "lambda (Dahlin) tuning",
    "cohen-coon": "Cohen & Coon (1953)",
    "zn": "Ziegler & Nichols (1942) from the ultimate point",
    "tl": "Tyreus & Luyben (1992) from the ultimate point",
    "pessen": "Pessen integral rule from the ultimate point",
    "some-overshoot": "'some overshoot' rule from the ultimate point",
    "no-overshoot": "'no overshoot' rule from the ultimate point",
}


#: stands in for "no model" where a rule's gains are built without one (never evaluated)
_NO_MODEL: Any = None
#: rules whose time parameter (``tau_c``/``lambda``) lets them tune a delay-free model
_TIME_PARAMETER_RULES = ("simc", "simc-improved", "imc", "lambda")


def _stated(g: RuleGains) -> dict[str, float]:
    return {"kc": g.kc, "ti": g.ti, "td": g.td}


@dataclass(frozen=True, slots=True)
class _Design:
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


def _conditions(conditions: LoopConditions | None, **flat: Any) -> LoopConditions:
    given = {k: v for k, v in flat.items() if v is not None and not (k == "noise_std" and v == 0)
             and not (k == "goal" and v == "load")}
    if conditions is not None:
        if not isinstance(conditions, LoopConditions):
            raise InvalidParameterError(
                f"`conditions` must be a LoopConditions; got {type(conditions).__name__}."
            )
        if given:
            raise InvalidParameterError(
                f"give `conditions` or the loop arguments ({', '.join(sorted(given))}), not both."
            )
        return conditions
    return LoopConditions(**{k: v for k, v in flat.items() if v is not None})


def _rule_gains(rule: str, design: Plant, controller: str, tau_c: float | None) -> RuleGains:
    if rule in ULTIMATE_RULES:
        ku, pu = design.ultimate_point()
        return ultimate_rule_gains(rule, ku, pu, controller)
    return model_rule_gains(rule, design, controller, tau_c)


def _from_rule(g: RuleGains, rule: str, reason: str, design: Plant, controller: str,
               cond: LoopConditions, filter_ratio: float, notes: list[str],
               warnings: list[str], ms_target: float | None) -> _Design:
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
        found = setpoint_weight_for(design, pid, cond, filter_ratio)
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
    return _Design(par.kp, par.ki, par.kd, tf, b, g.form, _stated(g), rule, reason, g.source,
                   tuple(notes) + g.notes, tuple(warnings), dict(g.parameters), ms_target,
                   design, h)


def _design(model: Plant, rule: str, controller: str, ms_target: float,
            tau_c: float | None, filter_ratio: float, cond: LoopConditions) -> _Design:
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
        except InvalidParameterError:
            failure = f"no stabilising controller with Ms <= {bound:.4g} was found"
        else:
            if res.success:
                if h is not None and res.sample_time is None:
                    notes.append(f"the sample time {h:g} s is below 1e-5 of the loop's horizon: "
                                 "designed as a continuous loop")
                elif h is not None:
                    notes.append(f"designed for the sampled loop at h = {h:g} s exactly (ZOH "
                                 "plant, discrete PID, derivative filter tf >= h)")
                return _Design(res.kp, res.ki, res.kd, res.tf, res.setpoint_weight, "parallel",
                               {"kp": res.kp, "ki": res.ki, "kd": res.kd}, "optimal", reason,
                               "Ms-constrained IAE optimisation (MIGO-style, Åström, "
                               "Panagopoulos & Hägglund 1998)", (*notes, res.message),
                               tuple(warnings), {"ms_max": bound, "iae_model": res.iae},
                               ms_target, design, res.sample_time)
            failure = f"no local search met every constraint (Ms {res.ms:.3g} at best)"
        fb: _Design | None = None
        fb_ms = math.inf
        if rule == "auto":
            # SIMC as the fallback, only if it meets the target on the model
            try:
                fb = _design(model, "simc", controller, ms_target, tau_c, filter_ratio, cond)
            except InvalidParameterError:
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
        raise _TargetError(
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
    g = _rule_gains(rule, design, controller, tau_c)
    if rule in ULTIMATE_RULES:
        ku, pu = g.parameters["ultimate_gain"], g.parameters["ultimate_period"]
        reason = (f"{RULES[rule]}, with the exact ultimate point of the model "
                  f"(Ku = {ku:.4g}, Pu = {pu:.4g} s)")
    else:
        reason = RULES[rule]
    return _from_rule(g, rule, reason, design, controller, cond, filter_ratio, notes,
                      warnings, None)


def _negated(d: _Design) -> _Design:
    stated = {k: (-v if k in ("kc", "kp", "ki", "kd") else v) for k, v in d.stated.items()}
    return replace(d, kp=-d.kp, ki=-d.ki, kd=-d.kd, stated=stated)


def _predict(model: Plant, d: _Design, cond: LoopConditions, evaluate: bool,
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


def _warnings(d: _Design, cond: LoopConditions, margins: Margins | None,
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


class _TargetError(InvalidParameterError):
    """A target (Ms, overshoot, noise) no controller met: the advice is in the message."""


def _failure(rule: str, err: InvalidParameterError, model: Plant, controller: str,
             ms_target: float, tau_c: float | None, filter_ratio: float,
             cond: LoopConditions) -> InvalidParameterError:
    """`err` with the rules that do work on `model` appended.

    Each rule is tried on the model; for 'auto' (an optimisation, seconds) only its
    preconditions are: a time scale and a stabilising starting controller.
    """
    from relaytune.tuning.optimize import _initial_gains

    if isinstance(err, _TargetError):
        return InvalidParameterError(str(err))
    works: list[str] = []
    probe = 0.2 * model._slowest_time()
    if rule not in ("auto", "optimal") and controller != "p":
        try:
            extra, _ = assumed_dead_time(model, cond.sample_time)
            _initial_gains(with_dead_time(model, model.dead_time + extra), controller)
            works.append("'auto'")
        except InvalidParameterError:
            pass
    for r in RULES:
        if r in (rule, "auto", "optimal"):
            continue
        try:
            _design(model, r, controller, ms_target, tau_c, filter_ratio, cond)
            works.append(repr(r))
        except InvalidParameterError:
            if r in _TIME_PARAMETER_RULES and tau_c is None:
                try:
                    _design(model, r, controller, ms_target, probe, filter_ratio, cond)
                    works.append(f"{r!r} with `closed_loop_time` (--closed-loop-time)")
                except InvalidParameterError:
                    pass
    msg = str(err).rstrip(".")
    tail = (f"rules that work for this model: {', '.join(works)}." if works
            else f"no rule applies to this model as a {controller.upper()}.")
    return InvalidParameterError(f"{msg}. {tail}")


def tune_pid(
    model: Plant,
    rule: str = "auto",
    *,
    controller: str = "pid",
    ms_target: float = 1.6,
    closed_loop_time: float | None = None,
    filter_ratio: float = FILTER_RATIO,
    evaluate: bool = True,
    sample_time: float | None = None,
    output_limits: tuple[float, float] | None = None,
    operating_input: float | None = None,
    setpoint_weight: float | None = None,
    noise_std: float = 0.0,
    goal: str = "load",
    max_overshoot: float | None = None,
    setpoint_step: float | None = None,
    load_step: float | None = None,
    conditions: LoopConditions | None = None,
) -> Tuning:
    """Tune a PI or PID controller for a process model and the loop it will run in.

    Parameters
    ----------
    model : Plant, str or control.TransferFunction
        The identified model: FOPDT, SOPDT, IPDT or IFOPDT for the model-based rules; any
        plant for 'auto', 'optimal' and the ultimate-point rules (Ku, Pu exact from the
        model). A plant spec or a python-control system is converted by
        :func:`relaytune.plants.as_plant`. Negative gains (reverse-acting processes) are
        tuned with the opposite controller sign: the result is the exact mirror of the
        direct-acting one.
    rule : str
        One of :data:`RULES`: 'auto' (default), 'optimal', 'simc', 'simc-improved',
        'amigo', 'imc', 'lambda', 'cohen-coon', 'zn', 'tl', 'pessen', 'some-overshoot',
        'no-overshoot'.
    controller : {'pid', 'pi', 'p'}
        Controller structure ('p' only for 'zn' and 'cohen-coon').
    ms_target : float
        Robustness target for 'optimal' and 'auto' (maximum sensitivity, > 1); met on the
        model or an error.
    closed_loop_time : float, optional
        ``tau_c`` of SIMC or ``lambda`` of IMC/lambda tuning in seconds; default per rule
        (SIMC ``tau_c = L``).
    filter_ratio : float
        ``N`` of the derivative filter, ``tf = td / N`` (ideal ``td``); default 10; never
        below `sample_time`.
    evaluate : bool
        Predict margins and closed-loop metrics on `model` (a few ms to 1 s).
    sample_time : float, optional
        The controller's period in seconds. 'auto'/'optimal' design the sampled loop
        exactly (ZOH plant, discrete PID); the rules get ``h/2`` added to the dead time.
        Predictions are of the sampled loop.
    output_limits : (float, float), optional
        Actuator limits in absolute input units (e.g. ``(0, 100)``): the predicted steps
        saturate there, with the PID's back-calculation anti-windup.
    operating_input : float, optional
        Input holding the operating point (absolute; default the middle of
        `output_limits`); a relay test measures it as the mean input over its cycles.
    setpoint_weight : float, optional
        Setpoint weight ``b`` (0..1); default 1 for goal 'load', chosen by the design for
        'setpoint' and 'no-overshoot'.
    noise_std : float
        Standard deviation of the measurement noise per sample (needs `sample_time`); the
        predicted noise in ``u`` is reported, warned about above 10 % of the actuator
        range, and kept within it by 'auto'/'optimal' when the range is known.
    goal : {'load', 'setpoint', 'no-overshoot'}
        What 'auto'/'optimal' optimise (:data:`~relaytune.tuning.GOALS`); for a rule the
        goal chooses the setpoint weight.
    max_overshoot : float, optional
        Set-point overshoot bound (fraction); default 0.1 for 'setpoint', 0.02 for
        'no-overshoot'.
    setpoint_step, load_step : float, optional
        Sizes of the predicted steps (see :class:`~relaytune.tuning.LoopConditions`).
    conditions : LoopConditions, optional
        All of the loop arguments above in one object (instead of them).

    Returns
    -------
    Tuning
        ``kp, ki, kd`` are always parallel-form gains; ``form`` and ``stated`` give the
        rule's own form, ``forms`` all three; ``warnings`` what to know before use.

    Raises
    ------
    InvalidParameterError
        Unknown rule or controller, a bad value, or a rule that does not apply to the
        model (the message names the rules that do), or an Ms target that cannot be met.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi")
    >>> round(t.kp, 4), round(t.ki, 4), t.form
    (0.5, 0.5, 'ideal')
    >>> r = tune_pid(FOPDT(gain=-1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi")
    >>> round(r.kp, 4), round(r.ki, 4)     # reverse acting: the mirror
    (-0.5, -0.5)
    """
    from relaytune.plants import as_plant

    model = as_plant(model, name="model")
    rule = check_choice("rule", rule, RULES)
    controller = check_choice("controller", controller, CONTROLLERS)
    ms_target = check_positive("ms_target", ms_target)
    if ms_target <= 1.0:
        raise InvalidParameterError(f"`ms_target` must be > 1 (every loop has Ms >= 1); got {ms_target}.")
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    if closed_loop_time is not None:
        closed_loop_time = check_positive("closed_loop_time", closed_loop_time, unit="seconds")
    cond = _conditions(conditions, sample_time=sample_time, output_limits=output_limits,
                       operating_input=operating_input, setpoint_weight=setpoint_weight,
                       noise_std=noise_std, goal=goal, max_overshoot=max_overshoot,
                       setpoint_step=setpoint_step, load_step=load_step)
    return _tune_pid(model, rule, controller, ms_target, closed_loop_time, filter_ratio,
                     evaluate, cond, suggest=True)


def _tune_pid(model: Plant, rule: str, controller: str, ms_target: float,
              closed_loop_time: float | None, filter_ratio: float, evaluate: bool,
              cond: LoopConditions, *, suggest: bool) -> Tuning:
    """:func:`tune_pid` on validated arguments; `suggest`: name working rules on failure."""
    if rule in ("auto", "optimal") and controller == "p":
        raise InvalidParameterError(f"rule {rule!r} tunes 'pi' or 'pid' controllers; got 'p'.")
    reverse = plant_sign(model) < 0
    design_model, design_cond = ((mirrored(model), mirrored_conditions(cond)) if reverse
                                 else (model, cond))
    try:
        d = _design(design_model, rule, controller, ms_target, closed_loop_time, filter_ratio,
                    design_cond)
    except InvalidParameterError as err:
        if not suggest:
            raise
        raise _failure(rule, err, design_model, controller, ms_target, closed_loop_time,
                       filter_ratio, design_cond) from None
    if reverse:
        d = _negated(d)
        d = replace(d, notes=(*d.notes, ("reverse-acting process (the output falls as the input "
                                        "rises): designed on -G, gains negated")))
    margins, metrics, u_noise, share = _predict(model, d, cond, evaluate)
    if metrics is not None and metrics.saturated:
        d = replace(d, notes=(*d.notes, ("the predicted responses reach the output limits "
                                        f"{cond.output_limits} (anti-windup active)")))
    if (d.ms_target is not None and margins is not None
            and not margins.ms <= d.ms_target * (1.0 + 1e-3)):
        raise InvalidParameterError(
            f"rule {d.rule!r} reached Ms = {margins.ms:.4g} on `model` {model.spec}, above the "
            f"{d.ms_target:g} target; raise `ms_target`."
        )
    warns = _warnings(d, cond, margins, metrics, u_noise, share)
    spec = d.design_model.spec
    if reverse:
        spec = mirrored(d.design_model).spec
    forms = convert_gains(d.kp, d.ki, d.kd)
    return Tuning(
        kp=d.kp, ki=d.ki, kd=d.kd, tf=d.tf, form=d.form, stated=d.stated, forms=forms,
        rule=d.rule, controller=controller, reason=d.reason, source=d.source, notes=d.notes,
        parameters=d.parameters, model=model.spec, ms_target=d.ms_target, margins=margins,
        metrics=metrics, setpoint_weight=d.b, goal=cond.goal, conditions=cond,
        u_noise=u_noise, u_noise_share=share,
        design_model=None if spec == model.spec else spec, warnings=tuple(warns),
    )


def tune_from_ultimate(
    ultimate_gain: float,
    ultimate_period: float,
    rule: str = "zn",
    controller: str = "pid",
    *,
    model: Plant | None = None,
    filter_ratio: float = FILTER_RATIO,
) -> Tuning:
    """Tune from an ultimate point (Ku, Pu), e.g. measured by a relay test as ``4h/(pi a)``.

    Parameters
    ----------
    ultimate_gain : float
        ``Ku`` (> 0; for a reverse-acting plant negate the resulting gains).
    ultimate_period : float
        ``Pu`` in seconds.
    rule : {'zn', 'tl', 'pessen', 'some-overshoot', 'no-overshoot'}
        The rule (table in :mod:`relaytune.tuning.rules_ultimate`).
    controller : {'pid', 'pi', 'p'}
        Controller structure (what the rule defines).
    model : Plant, optional
        If given, margins and closed-loop metrics are predicted on it.
    filter_ratio : float
        ``N`` of the derivative filter ``tf = td/N``.

    Returns
    -------
    Tuning

    Examples
    --------
    >>> t = tune_from_ultimate(2.0, 4.0, "zn", "pid")
    >>> t.kp, t.ki, t.kd
    (1.2, 0.6, 0.6)
    """
    from relaytune.plants import as_plant

    g = ultimate_rule_gains(rule, ultimate_gain, ultimate_period, controller)
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    plant = None if model is None else as_plant(model, name="model")
    reason = (f"{RULES[rule]} (Ku = {g.parameters['ultimate_gain']:.4g}, "
              f"Pu = {g.parameters['ultimate_period']:.4g} s as given)")
    cond = LoopConditions()
    d = _from_rule(g, rule, reason, plant if plant is not None else _NO_MODEL, controller, cond,
                   filter_ratio, [], [], None)
    margins = metrics = None
    if plant is not None:
        margins, metrics, _, _ = _predict(plant, d, cond, True)
    warns = _warnings(d, cond, margins, metrics, math.nan, math.nan)
    return Tuning(
        kp=d.kp, ki=d.ki, kd=d.kd, tf=d.tf, form=d.form, stated=d.stated,
        forms=convert_gains(d.kp, d.ki, d.kd), rule=rule, controller=controller, reason=reason,
        source=d.source, notes=d.notes, parameters=d.parameters,
        model=None if plant is None else plant.spec, margins=margins, metrics=metrics,
        conditions=cond, warnings=tuple(warns),
    )


def tune_all(
    model: Plant,
    *,
    controller: str = "pid",
    ms_target: float = 1.6,
    rules: tuple[str, ...] | None = None,
    evaluate: bool = True,
    conditions: LoopConditions | None = None,
) -> dict[str, Tuning]:
    """Every applicable rule on one model (for reports and side-by-side comparison).

    Rules that do not apply to the model or controller (e.g. 'imc' on an integrating
    model, 'pessen' as a PI) are left out rather than raising.

    Parameters
    ----------
    model : Plant
        The identified model.
    controller : {'pid', 'pi'}
        Controller structure.
    ms_target : float
        Robustness target for 'auto' and 'optimal'.
    rules : tuple of str, optional
        Rules to try; default all of :data:`RULES` except 'optimal' (which 'auto' covers).
    evaluate : bool
        Predict margins and metrics on `model`.
    conditions : LoopConditions, optional
        How the loop runs (sample time, limits, noise, goal), for every rule.

    Returns
    -------
    dict
        Rule name -> :class:`Tuning`, in the order tried.

    Examples
    --------
    >>> from relaytune.plants import IPDT
    >>> sorted(tune_all(IPDT(gain=1.0, dead_time=1.0), controller="pi", evaluate=False,
    ...                 rules=("simc", "imc", "zn", "pessen")))
    ['simc', 'zn']
    """
    from relaytune.plants import as_plant

    model = as_plant(model, name="model")
    controller = check_choice("controller", controller, CONTROLLERS)
    ms_target = check_positive("ms_target", ms_target)
    if ms_target <= 1.0:
        raise InvalidParameterError(f"`ms_target` must be > 1 (every loop has Ms >= 1); got {ms_target}.")
    cond = _conditions(conditions)
    names = tuple(r for r in RULES if r != "optimal") if rules is None else tuple(rules)
    for r in names:
        check_choice("rules", r, RULES)
    out: dict[str, Tuning] = {}
    for r in names:
        try:
            # (a rule that does not apply is left out: no need to find the ones that do)
            out[r] = _tune_pid(model, r, controller, ms_target, None, FILTER_RATIO, evaluate,
                               cond, suggest=False)
        except InvalidParameterError:
            continue
    return out
