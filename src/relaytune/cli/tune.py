"""``relaytune tune``: PI/PID gains, their form, predicted metrics and margins for a model.

The model comes from ``--plant SPEC``, from ``--from-json`` (the output of
``relaytune identify --json``) or from identifying the recording RUN.CSV, with
every option ``relaytune identify`` takes. From a recording, every structure is
identified independently (a failure is a reason, never the command's exit) and
the one whose exact response reproduces the cycles best is tuned; a controller is
recommended only from a model that reproduces the data.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from relaytune.cli._common import emit_json, nonnegative_float, parse_pair, positive_float
from relaytune.cli._identify_options import (
    add_identify_options,
    add_recording_options,
    identify_kwargs,
    measure_kwargs,
    read_recording,
)
from relaytune.cli._registry import summary
from relaytune.exceptions import (
    IdentificationError,
    InvalidDataError,
    InvalidParameterError,
    NoCrossoverError,
)

__all__ = ["SCHEMA_VERSION", "register", "run"]

#: version of the ``relaytune tune --json`` object (docs/tune-json.md)
SCHEMA_VERSION = 2
#: a --from-json file larger than this is refused unread
_MAX_JSON_BYTES = 10_000_000


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``tune`` parser to the sub-command set."""
    from relaytune.identification import STRUCTURES
    from relaytune.tuning import RULES

    p = sub.add_parser(
        "tune", help=summary("tune"),
        description="Tune a PI or PID controller and print its gains (parallel form "
        "C(s) = kp + ki/s + kd s, derivative filtered by tf), the form the rule is stated in, "
        "the predicted closed-loop metrics and the robustness margins on the model. The model "
        "comes from --plant SPEC, from --from-json (the output of 'relaytune identify --json') "
        "or from identifying the recording RUN.CSV (with every option of 'relaytune identify').",
    )
    p.add_argument("run", nargs="?", default=None, metavar="RUN.CSV",
                   help="a relay-experiment recording to identify and tune")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--plant", default=None, metavar="SPEC",
                     help="tune on this model, e.g. 'fopdt:K=1,T1=10,D=1' (see 'relaytune "
                     "simulate --help' for every spec form)")
    src.add_argument("--from-json", default=None, metavar="IDENT.JSON",
                     help="the JSON written by 'relaytune identify --json' (keys model, K, T1, "
                     "D, T2, limit_cycle{amplitude, period}, relay_height)")
    add_recording_options(p)
    add_identify_options(
        p, model_choices=(*STRUCTURES, "best"), model_default="best",
        model_help="model structure identified from RUN.CSV; 'best' (default) identifies FOPDT and "
        "SOPDT (and IPDT when the process integrates over the test) independently and tunes the one "
        "whose exact response reproduces the recorded cycles best (a richer structure when neither "
        "does); a named structure is the one tuned on (with --distinct-poles found for sopdt when "
        "the data show two lags), refused if it does not reproduce them")
    g = p.add_argument_group("tuning")
    g.add_argument("--rule", choices=tuple(RULES), default="auto",
                   help="tuning rule; default auto (Ms-constrained IAE optimisation with the "
                   "reason printed). zn/tl/pessen/some-overshoot/no-overshoot use the model's "
                   "exact ultimate point")
    g.add_argument("--controller", choices=("pid", "pi", "p"), default="pid",
                   help="controller structure; default pid ('p' only for zn and cohen-coon)")
    g.add_argument("--ms-target", type=positive_float, default=1.6, metavar="MS",
                   help="robustness target (maximum sensitivity) for auto/optimal; default 1.6")
    g.add_argument("--closed-loop-time", type=positive_float, default=None, metavar="S",
                   help="tau_c of SIMC or lambda of IMC/lambda tuning, seconds; default per rule")
    _add_tuning_options(p)
    p.add_argument("--json", action="store_true",
                   help="print the tuning as one JSON object (schema in docs/tune-json.md)")
    p.add_argument("--export", choices=("marlin", "klipper", "esphome", "arduino-pid", "json"),
                   default=None, help="also print the gains as that controller takes them, at "
                   "--export-period (docs/export.md)")
    p.add_argument("--export-period", type=positive_float, default=None, metavar="S",
                   help="the controller's sample period for --export; default --sample-time, "
                   "else the controller's usual one")
    p.add_argument("--export-output-range", default="0,1", metavar="LO,HI",
                   help="plant inputs of the controller's zero and full output, in the model's "
                   "units (0,100 for percent); default 0,1")
    p.set_defaults(func=run)
    return p


_GOALS = ("load", "setpoint", "no-overshoot")


def _add_tuning_options(p: argparse.ArgumentParser) -> None:
    """The options saying how the loop will run (sample time, limits, noise, goal)."""
    g = p.add_argument_group("the loop as it will run")
    g.add_argument("--sample-time", type=positive_float, default=None, metavar="S",
                   help="the controller's period in seconds: auto/optimal design the sampled "
                   "loop exactly (the rules add S/2 to the dead time), the derivative filter "
                   "is never below S, and the predictions are of the sampled loop")
    g.add_argument("--output-limits", default=None, metavar="LO,HI",
                   help="actuator limits in plant-input units, e.g. 0,100: the predicted steps "
                   "saturate there (with anti-windup); with --noise-std the u noise is "
                   "compared with the range")
    g.add_argument("--setpoint-weight", type=nonnegative_float, default=None, metavar="B",
                   help="setpoint weight b of the proportional term, 0..1; default 1 for "
                   "--goal load, chosen by the design for the other goals")
    g.add_argument("--noise-std", type=nonnegative_float, default=None, metavar="SIGMA",
                   help="measurement noise standard deviation per sample (plant-output units; "
                   "needs --sample-time): the predicted std of u is reported, warned about "
                   "above 10 %% of the actuator range and kept within it by auto/optimal")
    g.add_argument("--goal", choices=_GOALS, default="load",
                   help="what auto/optimal optimise under the Ms target: 'load' least "
                   "load-disturbance IAE (default), 'setpoint' least set-point IAE with at most "
                   "--max-overshoot (default 10 %%), 'no-overshoot' least load IAE with at most "
                   "2 %% set-point overshoot; for a rule it picks the setpoint weight")
    g.add_argument("--max-overshoot", type=nonnegative_float, default=None, metavar="PERCENT",
                   help="set-point overshoot bound in percent of the step; default per --goal")
    g.add_argument("--setpoint-step", type=float, default=None, metavar="R",
                   help="size of the predicted set-point step (output units); default 1, or "
                   "with --output-limits the step needing 20 %% of the range")
    g.add_argument("--load-step", type=float, default=None, metavar="D",
                   help="size of the predicted load step at the plant input (input units); "
                   "default 1, or 10 %% of the range with --output-limits")


def _tuning_kwargs(args: argparse.Namespace, *, sample_time: float | None = None,
                   noise_std: float | None = None, operating_input: float | None = None,
                   output_limits: tuple[float, float] | None = None) -> dict[str, Any]:
    """Keyword arguments of ``tune_pid`` from the options, over values seen in a recording.

    The keyword arguments are what identification observed (the recording's sample
    interval, the limit cycle's noise, the mean input over its cycles, the relay's output
    levels when they are the actuator's); an option the user gave wins.
    """
    limits = output_limits
    if args.output_limits is not None:
        lo, hi = parse_pair("--output-limits", args.output_limits)
        limits = (lo, hi)
    if args.setpoint_weight is not None and args.setpoint_weight > 1:
        raise InvalidParameterError(
            f"`--setpoint-weight` must lie in [0, 1]; got {args.setpoint_weight:g}."
        )
    noise = args.noise_std if args.noise_std is not None else noise_std
    h = args.sample_time if args.sample_time is not None else sample_time
    if noise and h is None:
        raise InvalidParameterError(
            f"`--noise-std` ({noise:g}) is the noise on one sample; give `--sample-time S` (the "
            "controller's period) as well."
        )
    if operating_input is not None and limits is not None:
        lo, hi = limits
        u0 = 0.0 if abs(operating_input) <= 1e-9 * (hi - lo) else operating_input  # rounding
        if not lo < u0 < hi:
            raise InvalidParameterError(
                f"`--output-limits` {lo:g},{hi:g} leave no room about the input the loop runs at, "
                f"u = {u0:.6g} (the recorded mean of u over the cycles): a controller at its limit "
                "cannot act. Give the actuator's real range with --output-limits."
            )
        operating_input = u0
    for name in ("setpoint_step", "load_step"):
        v = getattr(args, name)
        if v is not None and (v == 0 or not math.isfinite(v)):
            raise InvalidParameterError(
                f"`--{name.replace('_', '-')}` must be a non-zero finite number; got {v}."
            )
    return {
        "sample_time": h, "output_limits": limits, "operating_input": operating_input,
        "setpoint_weight": args.setpoint_weight, "noise_std": noise or 0.0, "goal": args.goal,
        "max_overshoot": None if args.max_overshoot is None else args.max_overshoot / 100.0,
        "setpoint_step": args.setpoint_step, "load_step": args.load_step,
    }


def _read_json(path: str) -> dict[str, Any]:
    """The object of an identification JSON file; one clear line for anything else."""
    p = Path(path)
    if not p.is_file():
        raise InvalidParameterError(f"`--from-json` {path}: no such file.")
    if p.stat().st_size > _MAX_JSON_BYTES:
        raise InvalidDataError(f"`--from-json` {path} is larger than 10 MB: not an identification JSON.")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InvalidDataError(
            f"`--from-json` {path} is not UTF-8 text: give the file 'relaytune identify --json' wrote."
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InvalidDataError(
            f"`--from-json` {path} is not valid JSON ({err.msg} at line {err.lineno})."
        ) from None
    except RecursionError:
        raise InvalidDataError(f"`--from-json` {path} is nested too deeply to be an identification JSON.") from None
    if not isinstance(data, dict):
        raise InvalidDataError(f"`--from-json` {path} must hold a JSON object; got {type(data).__name__}.")
    return data


def _identify_run(args: argparse.Namespace) -> tuple[Any, dict[str, Any], list[str], Any, dict[str, Any]]:
    """Identify RUN.CSV; return the identification, its JSON part, its warnings, the recording
    and the models of every plausible structure (best first)."""
    from relaytune.identification import DEFAULT_STRUCTURES, Identification, compare_models
    from relaytune.identification.selection import MAX_MISFIT

    rec, read_notes = read_recording(args, args.run)
    ident_kw = identify_kwargs(args)
    method = ident_kw.pop("method")
    chosen = args.model == "best"
    structures = DEFAULT_STRUCTURES if chosen else (args.model,)
    cmp = compare_models(rec, structures=structures, method=method, integrating=chosen,
                         **ident_kw, **measure_kwargs(args))
    if cmp.best is None:
        raise IdentificationError(f"no model could be identified from {args.run}: {cmp.reason}")
    two_lags = ("give two different lags (--distinct-poles), "
                if args.model == "sopdt" and not args.distinct_poles else "")
    best, plausible_names, selection, notes = cmp.best, cmp.plausible, cmp.reason, []
    if not chosen and best.structure != args.model:
        # the richer structures tried for a named one serve it (an overdamped quadratic is found
        # to be its two-lag SOPDT) but do not replace it: the named structure is the one tuned on
        named, mis = cmp.results.get(args.model), cmp.misfits.get(args.model, math.nan)
        closer = f"{best.structure} does, {100 * cmp.misfits[best.structure]:.3g} %"
        if not (isinstance(named, Identification) and mis <= MAX_MISFIT):
            raise IdentificationError(
                f"the named structure {args.model} does not reproduce the recorded cycles (misfit "
                f"{100 * mis:.3g} %; {closer}): let tune choose the structure (--model best), "
                f"{two_lags}or tune a model you trust with --plant/--from-json.")
        notes.append(f"the cycles are reproduced more closely by another structure ({closer}, "
                     f"against {100 * mis:.3g} %); tuned on the named {args.model} as asked "
                     "(--model best tunes on the closest).")
        best, plausible_names, selection = named, (args.model,), f"{args.model}: named by --model"
    elif not cmp.reproduces_data:
        mis = cmp.misfits.get(cmp.best.structure, math.nan)
        raise IdentificationError(
            f"no model reproduces the recorded cycles (best: {cmp.best.structure}, misfit "
            f"{100 * mis:.3g} %), so a controller tuned on it would be a guess: record a longer test "
            "with the relay's hysteresis above the noise, check --operating-point and --switching, "
            + ("" if chosen else "let tune choose the structure (--model best), ")
            + two_lags + "or tune a model you trust with --plant/--from-json."
        )
    part = {
        "structure": best.structure, "method": best.method, "plant": best.model.spec,
        "parameters": dict(best.parameters), "uncertainty": dict(best.uncertainty),
        "gain_source": best.gain_source, "residual": best.residual, "switching": best.switching,
        "reason": best.reason, "selection": selection, "misfits": dict(cmp.misfits),
        "alternatives": {k: (v.model.spec if not isinstance(v, str) else {"error": v})
                         for k, v in cmp.results.items() if k != best.structure},
        "plausible": list(plausible_names),
    }
    plausible = {k: v.model for k in plausible_names if isinstance(v := cmp.results[k], Identification)}
    return best, part, list(dict.fromkeys([*read_notes, *cmp.warnings, *notes])), rec, plausible


#: a design whose Ms on another plausible model exceeds its target by this factor is replaced
#: by the plausible model's design that is robust on all of them
_FRAGILE = 1.15


def _robust_tuning(tuning: Any, plausible: dict[str, Any], design: Any) -> tuple[Any, dict[str, Any], list[str]]:
    """The tuning to recommend when several models reproduce the data equally well.

    A PID tuned on the best-fitting model is checked on the others; when it is fragile on
    one (Ms beyond ``_FRAGILE`` times its target), each model's design is checked on all
    and the one with the smallest worst-case Ms is used instead. Returns the tuning, the
    check for the JSON (``{structure: Ms}`` of the tuning used, and what was replaced) and
    warnings.
    """
    from relaytune.exceptions import RelayTuneError
    from relaytune.tuning import evaluate_ms

    names = list(plausible)
    if len(names) < 2:
        return tuning, {}, []
    sample_time = tuning.conditions.sample_time if tuning.conditions is not None else None
    models = list(plausible.values())
    worst = {names[0]: evaluate_ms(tuning.pid, models, sample_time=sample_time)}
    designs = {names[0]: tuning}
    # fragile: far beyond what the design promised on its own model (its target, or a rule's Ms)
    own = worst[names[0]][0]
    target = max(tuning.ms_target if tuning.ms_target is not None else 0.0, own)
    if max(worst[names[0]]) > _FRAGILE * target:
        for name in names[1:]:
            try:
                designs[name] = design(plausible[name])
            except RelayTuneError:
                continue
            worst[name] = evaluate_ms(designs[name].pid, models, sample_time=sample_time)
    used = min(worst, key=lambda k: max(worst[k]))
    check = {"on_models": dict(zip(names, worst[used], strict=True)), "tuned_on": used}
    notes: list[str] = []
    fits = " and ".join(names)
    if used != names[0]:
        notes.append(f"{fits} reproduce the cycles about equally well, but the PID tuned on {names[0]} "
                     f"reaches Ms {max(worst[names[0]]):.3g} on one of them: tuned on {used} instead, "
                     f"whose PID keeps Ms <= {max(worst[used]):.3g} on all.")
    if max(worst[used]) > _FRAGILE * target:
        notes.append(f"{fits} reproduce the cycles about equally well and no PID tuned on one is robust on "
                     f"all (worst Ms {max(worst[used]):.3g}): record a longer test or a step test to tell "
                     "them apart, or tune a model you trust with --plant.")
    return designs[used], check, notes


def _relay_baseline(ident: Any) -> dict[str, Any] | None:
    """ZN PID from the classic Ku = 4h/(pi a) of the identification's limit cycle, if it has one."""
    from relaytune.tuning import tune_from_ultimate, ultimate_from_relay

    lc = getattr(ident, "limit_cycle", None)
    if lc is None:
        return None
    h, a, period = float(lc.relay_amplitude), float(lc.amplitude), float(lc.period)
    eps = float(lc.hysteresis) if math.isfinite(lc.hysteresis) else 0.0
    if not all(math.isfinite(v) and v > 0 for v in (h, a, period)):
        return None
    ku, pu = ultimate_from_relay(oscillation_amplitude=a, period=period, relay_amplitude=h,
                                 hysteresis=min(eps, 0.99 * a))
    sign = -1.0 if float(ident.parameters.get("K", 1.0)) < 0 else 1.0
    zn = tune_from_ultimate(sign * ku, pu, "zn", "pid")
    return {"ku": sign * ku, "pu": pu, "kp": zn.kp, "ki": zn.ki, "kd": zn.kd, "tf": zn.tf,
            "rule": "zn", "source": "Ku = 4h/(pi sqrt(a^2 - eps^2)) from the limit cycle"}


def _recorded_loop(rec: Any, ident: Any) -> dict[str, Any]:
    """What the recording says about the loop the controller will run in (options override it).

    A relay decided at the samples ran at the controller's period, so the record's sample
    interval is the sample time and its noise the noise per sample; the mean input over the
    cycles is the operating input. An analog relay's record says nothing about a sample time.
    """
    lc = ident.limit_cycle
    out: dict[str, Any] = {}
    if getattr(ident, "switching", "analog") == "sample":
        out["sample_time"] = float(rec.dt)
        if math.isfinite(lc.noise_std) and lc.noise_std > 0:
            out["noise_std"] = float(lc.noise_std)
    if math.isfinite(lc.u_mean):
        out["operating_input"] = float(lc.u_mean)
    return out


def _recorded_plant_check(rec: Any, tuning: Any) -> dict[str, Any] | None:
    """The controller on the plant the recording's sidecar names (a simulation), if any."""
    spec = rec.info.plant if rec is not None else None
    if spec is None:
        return None
    from relaytune.plants import parse_plant_spec
    from relaytune.tuning import evaluate_closed_loop, robustness

    plant = parse_plant_spec(spec)
    margins = robustness(plant, tuning.pid)
    metrics = evaluate_closed_loop(plant, tuning.pid)
    return {"plant": spec, "ms": margins.ms if margins.stable else math.inf,
            "stable": margins.stable, "iae_load": metrics.iae_load, "overshoot": metrics.overshoot}


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune tune``."""
    import warnings

    from relaytune.identification import Identification
    from relaytune.plants import parse_plant_spec
    from relaytune.tuning import tune_pid

    sources = [s for s in (args.run, args.plant, args.from_json) if s is not None]
    if len(sources) != 1:
        raise InvalidParameterError(
            "give exactly one model source: RUN.CSV, `--plant SPEC` or `--from-json IDENT.JSON`; "
            f"got {len(sources)}."
        )
    ident, ident_part, rec = None, None, None
    notes: list[str] = []
    plausible: dict[str, Any] = {}
    if args.plant is not None:
        model = parse_plant_spec(args.plant)
    elif args.from_json is not None:
        ident = Identification.from_dict(_read_json(args.from_json), args.from_json)
        model = ident.model
        notes.extend(ident.warnings)
    else:
        ident, ident_part, notes, rec, plausible = _identify_run(args)
        model = ident.model
    seen = _recorded_loop(rec, ident) if rec is not None else {}

    def design(plant: Any) -> Any:
        return tune_pid(plant, args.rule, controller=args.controller, ms_target=args.ms_target,
                        closed_loop_time=args.closed_loop_time, **_tuning_kwargs(args, **seen))

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tuning = design(model)
        tuning, check, robust_notes = _robust_tuning(tuning, plausible, design)
    notes.extend(f"tuning: {w.message}" for w in caught)
    notes.extend(robust_notes)
    if ident is not None and ident_part is not None and check:
        ident_part["robustness_check"] = check
        if check["tuned_on"] != ident.structure:
            model = plausible[check["tuned_on"]]
    out = tuning.to_dict()
    out["schema_version"] = SCHEMA_VERSION
    out["identification"] = ident_part
    out["relay_zn"] = None if ident is None else _relay_baseline(ident)
    try:
        ku, pu = model.ultimate_point()
        out["ultimate_model"] = {"ku": ku, "pu": pu}
    except NoCrossoverError:
        out["ultimate_model"] = None
    out["recorded_plant"] = _recorded_plant_check(rec, tuning)
    out["warnings"] = list(dict.fromkeys([*notes, *out.get("warnings", [])]))
    if args.export is not None:
        from relaytune.tuning.export import export_gains

        out["export"] = export_gains(tuning, args.export, sample_period=(args.export_period if args.export_period is not None
                                                    else args.sample_time),
                                     output_range=args.export_output_range, model=model).to_dict()
    if args.json:
        emit_json(out)
        return 0
    _print_human(out)
    if args.export is not None:
        print(out["export"]["text"])
        for note in out["export"]["notes"]:
            print(f"# {note}")
    return 0


def _fmt(x: Any) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.4g}"


def _print_loop(d: dict[str, Any]) -> None:
    c = d.get("conditions") or {}
    parts = []
    if c.get("sample_time") is not None:
        parts.append(f"sampled every {_fmt(c['sample_time'])} s")
    if c.get("output_limits") is not None:
        lo, hi = c["output_limits"]
        parts.append(f"output limits {_fmt(lo)}..{_fmt(hi)} around u = {_fmt(c['operating_input'])}")
    parts.append(f"setpoint weight b = {_fmt(d.get('setpoint_weight'))}")
    parts.append(f"goal {c.get('goal', 'load')}")
    if c.get("max_overshoot") is not None:
        parts.append(f"overshoot <= {_fmt(100 * c['max_overshoot'])} %")
    print("loop       " + ", ".join(parts))


def _print_human(d: dict[str, Any]) -> None:
    ident = d.get("identification")
    if ident is not None:
        print(f"identified {ident['structure']} by '{ident['method']}' (residual {_fmt(ident['residual'])}, "
              f"K from {ident['gain_source']}): {ident['selection']}")
        check = ident.get("robustness_check")
        if check:
            on = ", ".join(f"{k} {_fmt(v)}" for k, v in check["on_models"].items())
            print(f"plausible  the PID tuned on {check['tuned_on']} has Ms {on} on the models that "
                  "reproduce the cycles about equally well")
    from relaytune.plants import parse_plant_spec

    print(f"model      {parse_plant_spec(d['model']).label()}")
    print(f"rule       {d['rule']} ({d['controller'].upper()}): {d['source']}")
    print(f"reason     {d['reason']}")
    print(f"parallel   kp = {_fmt(d['kp'])}, ki = {_fmt(d['ki'])} 1/s, kd = {_fmt(d['kd'])} s, "
          f"tf = {_fmt(d['tf'])} s   C(s) = kp + ki/s + kd s/(tf s + 1)")
    ideal = d["forms"]["ideal"]
    print(f"ideal      kc = {_fmt(ideal['kc'])}, ti = {_fmt(ideal['ti'])} s, td = {_fmt(ideal['td'])} s"
          "   C(s) = kc (1 + 1/(ti s) + td s)")
    series = d["forms"]["series"]
    if series is not None:
        print(f"series     kc = {_fmt(series['kc'])}, ti = {_fmt(series['ti'])} s, "
              f"td = {_fmt(series['td'])} s   C(s) = kc (1 + 1/(ti s))(1 + td s)")
    print(f"stated in  {d['form']} form")
    for note in d["notes"]:
        print(f"note       {note}")
    m, g = d["metrics"], d["margins"]
    if g is not None:
        print(f"margins    Ms = {_fmt(g['ms'])}, Mt = {_fmt(g['mt'])}, gain margin = {_fmt(g['gm'])}, "
              f"phase margin = {_fmt(g['pm'])} deg, delay margin = {_fmt(g['delay_margin'])} s"
              + ("" if g["stable"] else "   UNSTABLE"))
    _print_loop(d)
    if m is not None:
        print(f"predicted  load step of {_fmt(m['load_step'])}: IAE = {_fmt(m['iae_load'])}, peak = "
              f"{_fmt(m['peak_load'])}; setpoint step of {_fmt(m['setpoint_step'])}: overshoot = "
              f"{_fmt(None if m['overshoot'] is None else 100 * m['overshoot'])} %, rise = "
              f"{_fmt(m['rise_time'])} s, settling = {_fmt(m['settling_time'])} s, peak du = "
              f"{_fmt(m['peak_control'])}" + ("   (reaches the output limits)" if m["saturated"] else ""))
    if d.get("u_noise") is not None and math.isfinite(d["u_noise"]):
        share = d.get("u_noise_share")
        print(f"u noise    std {_fmt(d['u_noise'])} from measurement noise "
              f"{_fmt(d['conditions']['noise_std'])}"
              + (f" = {_fmt(100 * share)} % of the actuator range"
                 if share is not None and math.isfinite(share) else ""))
    um = d.get("ultimate_model")
    if um is not None:
        print(f"ultimate   exact from the model: Ku = {_fmt(um['ku'])}, Pu = {_fmt(um['pu'])} s")
    zn = d.get("relay_zn")
    if zn is not None:
        print(f"baseline   Ziegler-Nichols from 4h/(pi a): Ku = {_fmt(zn['ku'])}, Pu = {_fmt(zn['pu'])} s, "
              f"kp = {_fmt(zn['kp'])}, ki = {_fmt(zn['ki'])}, kd = {_fmt(zn['kd'])}")
    chk = d.get("recorded_plant")
    if chk is not None:
        print(f"check      on the recorded plant {chk['plant']} (from the sidecar): Ms = {_fmt(chk['ms'])}, "
              f"load IAE = {_fmt(chk['iae_load'])}, overshoot = {_fmt(100 * chk['overshoot'])} %"
              + ("" if chk["stable"] else "   UNSTABLE"))
    for w in d.get("warnings", []):
        print(f"warning    {w}")
