"""``relaytune tune``: PI/PID gains, their form, predicted metrics and margins for a model."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from relaytune.cli._common import emit_json, positive_float
from relaytune.exceptions import InvalidDataError, InvalidParameterError
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, Plant, UnstableFOPDT, parse_plant_spec
from relaytune.tuning import RULES, tune_from_ultimate, tune_pid, ultimate_from_relay

__all__ = ["model_from_json", "register", "run"]

_STRUCTURES = ("fopdt", "sopdt", "ipdt", "ifopdt", "ufopdt")


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``tune`` parser to the sub-command set."""
    p = sub.add_parser(
        "tune", help="tune a PI/PID controller for an identified model",
        description="Tune a PI or PID controller and print its gains (parallel form "
        "C(s) = kp + ki/s + kd s, derivative filtered by tf), the form the rule is stated in, "
        "the predicted closed-loop metrics and the robustness margins on the model. The model "
        "comes from --plant SPEC, from --from-json (the output of 'relaytune identify --json') "
        "or from identifying the recording RUN.CSV.",
    )
    p.add_argument("run", nargs="?", default=None, metavar="RUN.CSV",
                   help="a relay-experiment recording to identify and tune (needs the "
                   "identification module)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--plant", default=None, metavar="SPEC",
                     help="tune on this model, e.g. 'fopdt:K=1,T1=10,D=1' (see 'relaytune "
                     "simulate --help' for every spec form)")
    src.add_argument("--from-json", default=None, metavar="IDENT.JSON",
                     help="the JSON written by 'relaytune identify --json' (keys model, K, T1, "
                     "D, T2, limit_cycle{amplitude, period}, relay_height)")
    p.add_argument("--model", choices=(*_STRUCTURES, "best"), default="best",
                   help="model structure identified from RUN.CSV; 'best' (default) identifies "
                   "FOPDT and SOPDT and keeps the one with the smaller residual, which is what "
                   "keeps the recommended PID within 1.3x of the best IAE (docs/benchmarks.md, "
                   "autotune); use ipdt/ifopdt/ufopdt for integrating or unstable processes")
    p.add_argument("--rule", choices=tuple(RULES), default="auto",
                   help="tuning rule; default auto (Ms-constrained IAE optimisation with the "
                   "reason printed). zn/tl/pessen/some-overshoot/no-overshoot use the model's "
                   "exact ultimate point")
    p.add_argument("--controller", choices=("pid", "pi", "p"), default="pid",
                   help="controller structure; default pid ('p' only for zn and cohen-coon)")
    p.add_argument("--ms-target", type=positive_float, default=1.6, metavar="MS",
                   help="robustness target (maximum sensitivity) for auto/optimal; default 1.6")
    p.add_argument("--closed-loop-time", type=positive_float, default=None, metavar="S",
                   help="tau_c of SIMC or lambda of IMC/lambda tuning, seconds; default per rule")
    p.add_argument("--json", action="store_true",
                   help="print the tuning as one JSON object (schema in docs/tune-json.md)")
    p.add_argument("--export", choices=("marlin", "klipper", "esphome", "arduino-pid", "json"),
                   default=None, help="also print the gains as that controller takes them, at "
                   "--export-period (docs/export.md)")
    p.add_argument("--export-period", type=positive_float, default=None, metavar="S",
                   help="the controller's sample period for --export; default its usual one")
    p.add_argument("--export-output-range", default="0,1", metavar="LO,HI",
                   help="plant inputs of the controller's zero and full output, in the model's "
                   "units (0,100 for percent); default 0,1")
    p.set_defaults(func=run)
    return p


def _number(obj: dict[str, Any], key: str, path: str) -> float | None:
    value = obj.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidDataError(f"`{key}` in {path} must be a finite number; got {value!r}.")
    return float(value)


def model_from_json(data: dict[str, Any], path: str = "the JSON") -> Plant:
    """Build the model of an identification JSON (keys model, K, T1, D, T2, or plant spec).

    Examples
    --------
    >>> model_from_json({"model": "fopdt", "K": 2.0, "T1": 5.0, "D": 1.0}).spec
    'fopdt:K=2,T1=5,D=1'
    """
    if not isinstance(data, dict):
        raise InvalidDataError(f"{path} must hold a JSON object; got {type(data).__name__}.")
    kind = data.get("model")
    if isinstance(kind, dict):  # tolerate {"model": {"structure": ..., "spec": ...}}
        if isinstance(kind.get("spec"), str):
            return parse_plant_spec(kind["spec"])
        kind = kind.get("structure")
    if isinstance(kind, str) and ":" in kind:
        return parse_plant_spec(kind)
    if isinstance(data.get("plant"), str) and ":" in data["plant"]:
        # 'relaytune identify --json' also writes the exact model spec (keeps distinct poles)
        return parse_plant_spec(data["plant"])
    if kind not in _STRUCTURES:
        raise InvalidDataError(
            f"`model` in {path} must be one of {', '.join(_STRUCTURES)}; got {kind!r}."
        )
    params = data.get("parameters") if isinstance(data.get("parameters"), dict) else data
    K = _number(params, "K", path)
    T1 = _number(params, "T1", path)
    D = _number(params, "D", path)
    T2 = _number(params, "T2", path)
    missing = [k for k, v in (("K", K), ("D", D)) if v is None]
    if kind not in ("ipdt",) and T1 is None:
        missing.append("T1")
    if missing:
        raise InvalidDataError(f"{path} lacks {', '.join(missing)} for a {kind} model.")
    if kind == "fopdt":
        return FOPDT(gain=K, time_constant=T1, dead_time=D)
    if kind == "sopdt":
        return SOPDT(gain=K, time_constant=T1, dead_time=D, time_constant2=T2)
    if kind == "ipdt":
        return IPDT(gain=K, dead_time=D)
    if kind == "ifopdt":
        return IFOPDT(gain=K, time_constant=T1, dead_time=D)
    return UnstableFOPDT(gain=K, time_constant=T1, dead_time=D)


def _identify_run(path: str, structure: str) -> tuple[Plant, dict[str, Any]]:
    try:
        from relaytune.identification import identify  # type: ignore[attr-defined]
        from relaytune.io import read_experiment  # type: ignore[attr-defined]
    except ImportError:
        raise InvalidParameterError(
            f"tuning from the recording {path!r} needs the identification module "
            "(relaytune.identification.identify and relaytune.io.read_experiment), which this "
            "installation lacks; identify the model first and pass `--plant SPEC` or "
            "`--from-json IDENT.JSON`."
        ) from None
    rec = read_experiment(path)
    if structure != "best":
        ident = identify(rec, model=structure)
        return ident.model, ident.to_dict()
    # the structure that reproduces the cycle better; the benchmark shows why it matters: an
    # FOPDT of a second-order plant hides the lag derivative action uses, a double-pole SOPDT
    # of a first-order plant invents a roll-off
    fits = [identify(rec, model=s) for s in ("fopdt", "sopdt")]
    ident = min(fits, key=lambda f: f.residual)
    out = ident.to_dict()
    out["structure_choice"] = {f.structure: f.residual for f in fits}
    return ident.model, out


def _relay_baseline(data: dict[str, Any], path: str) -> dict[str, Any] | None:
    """ZN PID from the classic Ku = 4h/(pi a) of the limit cycle, if the JSON has it."""
    lc = data.get("limit_cycle")
    if not isinstance(lc, dict):
        return None
    relay = data.get("relay") if isinstance(data.get("relay"), dict) else {}
    # the relay amplitude h: top-level relay_height, else relay.amplitude, else the cycle's own
    hh = _number(data, "relay_height", path)
    if hh is None:
        hh = _number(relay, "amplitude", path)
    if hh is None:
        hh = _number(lc, "relay_amplitude", path)
    a = _number(lc, "amplitude", path)
    period = _number(lc, "period", path)
    eps = _number(lc, "hysteresis", path) or 0.0
    if a is None or period is None or hh is None:
        return None
    ku, pu = ultimate_from_relay(a, period, hh, hysteresis=eps)
    zn = tune_from_ultimate(ku, pu, "zn", "pid")
    return {"ku": ku, "pu": pu, "kp": zn.kp, "ki": zn.ki, "kd": zn.kd, "tf": zn.tf,
            "rule": "zn", "source": "Ku = 4h/(pi sqrt(a^2 - eps^2)) from the limit cycle"}


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune tune``."""
    sources = [s for s in (args.run, args.plant, args.from_json) if s is not None]
    if len(sources) != 1:
        raise InvalidParameterError(
            "give exactly one model source: RUN.CSV, `--plant SPEC` or `--from-json IDENT.JSON`; "
            f"got {len(sources)}."
        )
    baseline = None
    data: dict[str, Any] = {}
    if args.plant is not None:
        model = parse_plant_spec(args.plant)
    elif args.from_json is not None:
        text = Path(args.from_json).read_text(encoding="utf-8")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InvalidDataError(
                f"`--from-json` {args.from_json} is not valid JSON ({err.msg} at line {err.lineno})."
            ) from None
        model = model_from_json(data, args.from_json)
        baseline = _relay_baseline(data, args.from_json)
    else:
        model, data = _identify_run(args.run, args.model)
        baseline = _relay_baseline(data, args.run)
    tuning = tune_pid(model, args.rule, controller=args.controller, ms_target=args.ms_target,
                      closed_loop_time=args.closed_loop_time)
    out = tuning.to_dict()
    out["relay_zn"] = baseline
    try:
        ku, pu = model.ultimate_point()
        out["ultimate_model"] = {"ku": ku, "pu": pu}
    except InvalidParameterError:
        out["ultimate_model"] = None
    if isinstance(data.get("structure_choice"), dict):
        out["structure_residuals"] = data["structure_choice"]
    if args.export is not None:
        from relaytune.tuning.export import export_gains

        out["export"] = export_gains(tuning, args.export, sample_period=args.export_period,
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


def _print_human(d: dict[str, Any]) -> None:
    print(f"model      {d['model']}")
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
    if m is not None:
        print(f"predicted  load step: IAE = {_fmt(m['iae_load'])}, peak = {_fmt(m['peak_load'])}; "
              f"setpoint step: overshoot = {_fmt(100 * m['overshoot'])} %, rise = "
              f"{_fmt(m['rise_time'])} s, settling = {_fmt(m['settling_time'])} s, peak u = "
              f"{_fmt(m['peak_control'])}")
    um = d.get("ultimate_model")
    if um is not None:
        print(f"ultimate   exact from the model: Ku = {_fmt(um['ku'])}, Pu = {_fmt(um['pu'])} s")
    zn = d.get("relay_zn")
    if zn is not None:
        print(f"baseline   Ziegler-Nichols from 4h/(pi a): Ku = {_fmt(zn['ku'])}, Pu = {_fmt(zn['pu'])} s, "
              f"kp = {_fmt(zn['kp'])}, ki = {_fmt(zn['ki'])}, kd = {_fmt(zn['kd'])}")
