"""Public entry points: :func:`tune_pid` (from a model), :func:`tune_all` and
:func:`tune_from_ultimate`."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from relaytune._validation import check_choice, check_positive
from relaytune.exceptions import InvalidParameterError, NotApplicableError
from relaytune.plants import Plant
from relaytune.tuning import _designer as d_
from relaytune.tuning.conditions import LoopConditions
from relaytune.tuning.design import mirrored, mirrored_conditions
from relaytune.tuning.forms import convert_gains
from relaytune.tuning.optimize import FILTER_RATIO
from relaytune.tuning.result import Tuning
from relaytune.tuning.robustness import plant_sign
from relaytune.tuning.rules import CONTROLLERS, RULES
from relaytune.tuning.rules_ultimate import ultimate_rule_gains

__all__ = ["CONTROLLERS", "RULES", "tune_all", "tune_from_ultimate", "tune_pid"]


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
        Unknown rule or controller, or a bad value.
    NotApplicableError
        A rule that does not apply to the model or controller (the message names the rules
        that do), or an Ms target that cannot be met.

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
        raise NotApplicableError(f"rule {rule!r} tunes 'pi' or 'pid' controllers; got 'p'.")
    reverse = plant_sign(model) < 0
    design_model, design_cond = ((mirrored(model), mirrored_conditions(cond)) if reverse
                                 else (model, cond))
    try:
        d = d_.design_gains(design_model, rule, controller, ms_target, closed_loop_time, filter_ratio,
                    design_cond)
    except NotApplicableError as err:
        if not suggest:
            raise
        raise d_.with_suggestions(rule, err, design_model, controller, ms_target, closed_loop_time,
                       filter_ratio, design_cond) from None
    if reverse:
        d = d_.negated(d)
        d = replace(d, notes=(*d.notes, ("reverse-acting process (the output falls as the input "
                                        "rises): designed on -G, gains negated")))
    margins, metrics, u_noise, share = d_.predict(model, d, cond, evaluate)
    if metrics is not None and metrics.saturated:
        d = replace(d, notes=(*d.notes, ("the predicted responses reach the output limits "
                                        f"{cond.output_limits} (anti-windup active)")))
    if (d.ms_target is not None and margins is not None
            and not margins.ms <= d.ms_target * (1.0 + 1e-3)):
        raise NotApplicableError(
            f"rule {d.rule!r} reached Ms = {margins.ms:.4g} on `model` {model.spec}, above the "
            f"{d.ms_target:g} target; raise `ms_target`."
        )
    warns = d_.collect_warnings(d, cond, margins, metrics, u_noise, share)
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
        ``Ku``, non-zero; negative for a reverse-acting process (the plant's gain sign
        times the relay's magnitude ``4h/(pi a)``): the gains then come out negated.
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
    >>> tune_from_ultimate(-2.0, 4.0, "zn", "pid").kp   # reverse acting
    -1.2
    """
    from relaytune._validation import as_float
    from relaytune.plants import as_plant

    ku = as_float("ultimate_gain", ultimate_gain)
    if ku == 0.0:
        raise InvalidParameterError(
            "`ultimate_gain` must be non-zero (negative for a reverse-acting process); got 0."
        )
    reverse = ku < 0
    g = ultimate_rule_gains(rule, abs(ku), ultimate_period, controller)
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    plant = None if model is None else as_plant(model, name="model")
    reason = (f"{RULES[rule]} (Ku = {g.parameters['ultimate_gain']:.4g}, "
              f"Pu = {g.parameters['ultimate_period']:.4g} s as given)")
    cond = LoopConditions()
    d = d_.from_rule(g, rule, reason, plant if plant is not None else d_.NO_MODEL, controller,
                     cond, filter_ratio, [], [], None)
    if reverse:
        d = replace(d_.negated(d), notes=(*d.notes, "negative Ku: reverse-acting, gains negated"))
    margins = metrics = None
    if plant is not None:
        margins, metrics, _, _ = d_.predict(plant, d, cond, True)
    warns = d_.collect_warnings(d, cond, margins, metrics, math.nan, math.nan)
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

    Rules that do not apply to the model or controller (those :func:`tune_pid` refuses with
    :class:`~relaytune.exceptions.NotApplicableError`, e.g. 'imc' on an integrating model,
    'pessen' as a PI) are left out rather than raising.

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
        except NotApplicableError:
            continue
    return out
