"""Public entry points: :func:`tune_pid` (from a model) and :func:`tune_from_ultimate`."""

from __future__ import annotations

from relaytune._validation import check_choice, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.relay import PID
from relaytune.tuning._gains import RuleGains
from relaytune.tuning.auto import recommend_rule
from relaytune.tuning.closed_loop import evaluate_closed_loop
from relaytune.tuning.forms import convert_gains
from relaytune.tuning.optimize import FILTER_RATIO, optimize_pid
from relaytune.tuning.result import Tuning
from relaytune.tuning.robustness import plant_sign, robustness
from relaytune.tuning.rules_model import MODEL_RULES, model_rule_gains
from relaytune.tuning.rules_ultimate import ULTIMATE_RULES, ultimate_rule_gains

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


def _stated(g: RuleGains) -> dict[str, float]:
    return {"kc": g.kc, "ti": g.ti, "td": g.td}


def _build(g: RuleGains, *, rule: str, controller: str, reason: str, model: Plant | None,
           ms_target: float | None, evaluate: bool, filter_ratio: float) -> Tuning:
    par = g.parallel()
    forms = convert_gains(par.kp, par.ki, par.kd)
    tf = abs(forms.ideal.td) / filter_ratio if par.kd else 0.0
    return _finish(par.kp, par.ki, par.kd, tf, form=g.form, stated=_stated(g), forms=forms,
                   rule=rule, controller=controller, reason=reason, source=g.source,
                   notes=g.notes, parameters=dict(g.parameters), model=model,
                   ms_target=ms_target, evaluate=evaluate)


def _finish(kp: float, ki: float, kd: float, tf: float, *, model: Plant | None,
            evaluate: bool, **kw: object) -> Tuning:
    margins = metrics = None
    if model is not None and evaluate:
        pid = PID(kp=kp, ki=ki, kd=kd, tf=tf)
        margins = robustness(model, pid)
        metrics = evaluate_closed_loop(model, pid)
    return Tuning(kp=kp, ki=ki, kd=kd, tf=tf, model=None if model is None else model.spec,
                  margins=margins, metrics=metrics, **kw)  # type: ignore[arg-type]


def tune_pid(
    model: Plant,
    rule: str = "auto",
    *,
    controller: str = "pid",
    ms_target: float = 1.6,
    closed_loop_time: float | None = None,
    filter_ratio: float = FILTER_RATIO,
    evaluate: bool = True,
) -> Tuning:
    """Tune a PI or PID controller for a process model.

    Parameters
    ----------
    model : Plant
        The identified model: FOPDT, SOPDT, IPDT or IFOPDT for the model-based rules; any
        plant for 'auto', 'optimal' and the ultimate-point rules (Ku, Pu exact from the
        model).
    rule : str
        One of :data:`RULES`: 'auto' (default), 'optimal', 'simc', 'simc-improved',
        'amigo', 'imc', 'lambda', 'cohen-coon', 'zn', 'tl', 'pessen', 'some-overshoot',
        'no-overshoot'.
    controller : {'pid', 'pi', 'p'}
        Controller structure ('p' only for 'zn' and 'cohen-coon').
    ms_target : float
        Robustness target for 'optimal' and 'auto' (maximum sensitivity, > 1).
    closed_loop_time : float, optional
        ``tau_c`` of SIMC or ``lambda`` of IMC/lambda tuning in seconds; default per rule
        (SIMC ``tau_c = L``).
    filter_ratio : float
        ``N`` of the derivative filter, ``tf = td / N`` (ideal ``td``); default 10.
    evaluate : bool
        Predict margins and closed-loop metrics on `model` (a few ms to 1 s).

    Returns
    -------
    Tuning
        ``kp, ki, kd`` are always parallel-form gains; ``form`` and ``stated`` give the
        rule's own form, ``forms`` all three.

    Raises
    ------
    InvalidParameterError
        Unknown rule or controller, a rule that does not apply to the model, or a bad
        value.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> t = tune_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi")
    >>> round(t.kp, 4), round(t.ki, 4), t.form
    (0.5, 0.5, 'ideal')
    """
    if not isinstance(model, Plant):
        raise InvalidParameterError(f"`model` must be a relaytune Plant; got {type(model).__name__}.")
    rule = check_choice("rule", rule, RULES)
    controller = check_choice("controller", controller, CONTROLLERS)
    ms_target = check_positive("ms_target", ms_target)
    if ms_target <= 1.0:
        raise InvalidParameterError(f"`ms_target` must be > 1 (every loop has Ms >= 1); got {ms_target}.")
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    common = {"model": model, "evaluate": evaluate, "filter_ratio": filter_ratio}
    if rule in ("auto", "optimal"):
        if controller == "p":
            raise InvalidParameterError(f"rule {rule!r} tunes 'pi' or 'pid' controllers; got 'p'.")
        if rule == "auto":
            choice = recommend_rule(model, controller=controller, ms_target=ms_target)
            bound, reason = choice.model_ms, choice.reason
        else:
            bound = ms_target
            reason = f"least load-disturbance IAE on the model under Ms <= {ms_target:g}"
        try:
            res = optimize_pid(model, ms_max=bound, controller=controller, filter_ratio=filter_ratio)
            ok = res.success
        except InvalidParameterError:
            ok = False
        if ok:
            forms = convert_gains(res.kp, res.ki, res.kd)
            return _finish(res.kp, res.ki, res.kd, res.tf, form="parallel",
                           stated={"kp": res.kp, "ki": res.ki, "kd": res.kd}, forms=forms,
                           rule="optimal", controller=controller, reason=reason,
                           source="Ms-constrained IAE optimisation (MIGO-style, Åström, "
                           "Panagopoulos & Hägglund 1998)", notes=(res.message,),
                           parameters={"ms_max": bound, "iae_model": res.iae},
                           ms_target=ms_target, model=model, evaluate=evaluate)
        if rule == "optimal":
            raise InvalidParameterError(
                f"the Ms-constrained optimisation found no feasible controller for `model` "
                f"{model.spec} under Ms <= {ms_target:g}; relax `ms_target` or use a rule."
            )
        try:
            g = model_rule_gains("simc", model, controller, closed_loop_time)
        except InvalidParameterError as err:
            raise InvalidParameterError(
                f"no controller found for `model` {model.spec}: the Ms-constrained optimisation "
                f"found no feasible PID under Ms <= {bound:g} and the SIMC fallback does not "
                f"apply ({err}). Relax `ms_target` or pass a standard model."
            ) from None
        reason = f"optimisation failed, SIMC fallback; {choice.reason}"
        return _build(g, rule="simc", controller=controller, reason=reason,
                      ms_target=ms_target, **common)  # type: ignore[arg-type]
    if rule in ULTIMATE_RULES:
        ku, pu = model.ultimate_point()
        g = ultimate_rule_gains(rule, ku, pu, controller)
        sign = plant_sign(model)
        if sign < 0:
            g = RuleGains(kc=-g.kc, ti=g.ti, td=g.td, form=g.form, source=g.source,
                          notes=g.notes, parameters=g.parameters)
        reason = (f"{RULES[rule]}, with the exact ultimate point of the model "
                  f"(Ku = {ku:.4g}, Pu = {pu:.4g} s)")
        return _build(g, rule=rule, controller=controller, reason=reason, ms_target=None,
                      **common)  # type: ignore[arg-type]
    if rule not in MODEL_RULES:  # pragma: no cover - RULES and the tables agree
        raise InvalidParameterError(f"`rule` {rule!r} is not implemented.")
    g = model_rule_gains(rule, model, controller, closed_loop_time)
    return _build(g, rule=rule, controller=controller, reason=RULES[rule], ms_target=None,
                  **common)  # type: ignore[arg-type]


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
    g = ultimate_rule_gains(rule, ultimate_gain, ultimate_period, controller)
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    if model is not None and not isinstance(model, Plant):
        raise InvalidParameterError(f"`model` must be a relaytune Plant; got {type(model).__name__}.")
    reason = (f"{RULES[rule]} (Ku = {g.parameters['ultimate_gain']:.4g}, "
              f"Pu = {g.parameters['ultimate_period']:.4g} s as given)")
    return _build(g, rule=rule, controller=controller, reason=reason, model=model,
                  ms_target=None, evaluate=model is not None, filter_ratio=filter_ratio)




def tune_all(
    model: Plant,
    *,
    controller: str = "pid",
    ms_target: float = 1.6,
    rules: tuple[str, ...] | None = None,
    evaluate: bool = True,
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
    names = tuple(r for r in RULES if r != "optimal") if rules is None else tuple(rules)
    for r in names:
        check_choice("rules", r, RULES)
    out: dict[str, Tuning] = {}
    for r in names:
        try:
            out[r] = tune_pid(model, r, controller=controller, ms_target=ms_target,
                              evaluate=evaluate)
        except InvalidParameterError:
            continue
    return out
