"""``relaytune spice``: run the reference relay rig in ngspice, or write its netlist."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from relaytune.cli._common import emit_json, nonnegative_float, positive_float
from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidParameterError

if TYPE_CHECKING:
    from relaytune.spice import CircuitParameters

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``spice`` parser to the sub-command set."""
    from relaytune.spice.netlist import COMPARATOR_PRESETS  # numpy: only when this command runs

    p = sub.add_parser(
        "spice", help=summary("spice"),
        description="Simulate the reference hardware (op-amp comparator relay, 5 RC process stages, "
        "3 buffered RC delay stages; reference Chapter 4) in ngspice and write a CSV with columns "
        "t,u,y (u: comparator output, y: last-stage output) plus a JSON sidecar with the circuit "
        "parameters. Needs ngspice (sudo apt-get install ngspice); --netlist-only does not.",
    )
    p.add_argument("--vsat", type=positive_float, default=10.0, metavar="V",
                   help="comparator saturation voltage = relay height h in volts; default 10")
    p.add_argument("--R", dest="resistances", default="10k", metavar="R1,...",
                   help="R1..R8 in ohms: one value for all, 8 values joined by '+', or runs like "
                   "'10k*5+4.7k*3'; default 10k")
    p.add_argument("--C", dest="capacitances", default="10u", metavar="C1,...",
                   help="C1..C8 in farads, same forms as --R (e.g. '10u*8'); default 10u")
    p.add_argument("--comparator", choices=tuple(COMPARATOR_PRESETS), default="ideal",
                   help="'ideal': gain 1e6, 1e4 V/us and ideal buffers; 'opamp': a 741-class "
                   "op-amp (gain 2e5, 0.5 V/us) and AD8031 buffers (80 dB, 80 MHz); default ideal")
    p.add_argument("--hysteresis", type=nonnegative_float, default=0.0, metavar="V",
                   help="comparator switching threshold eps in volts (positive-feedback resistor "
                   "pair); default 0")
    p.add_argument("--ladder", action="store_true",
                   help="process stages 1-5 as an unbuffered RC ladder (each stage loads the one "
                   "before) instead of buffered stages (eq. 4.1)")
    p.add_argument("--noise", type=nonnegative_float, default=0.0, metavar="STD",
                   help="white measurement noise added to y (V); default 0")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="circuit time in seconds; default 40 estimated periods plus settling")
    p.add_argument("--step", type=positive_float, default=None, metavar="DT",
                   help="output interval and largest time step in seconds; default period/2000")
    p.add_argument("--seed", type=int, default=None, metavar="N", help="seed of the noise")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--out", metavar="FILE", help="experiment file (.csv or .parquet) + .json sidecar")
    out.add_argument("--netlist-only", metavar="CIR",
                     help="only write the ngspice netlist (.cir) and exit (no ngspice needed)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)
    return p


def _stages(flag: str, text: str) -> tuple[float, ...]:
    from relaytune.spice.netlist import stage_values_from_text

    try:
        return stage_values_from_text(flag[-1], text)
    except InvalidParameterError as err:
        raise InvalidParameterError(
            f"`{flag}` must be 1 or 8 component values like '10k', '10k*5+4.7k*3' or '10u*8'; got "
            f"{text!r} ({err})"
        ) from None


def build_parameters(args: argparse.Namespace) -> CircuitParameters:
    """The circuit described by the command-line options."""
    from relaytune.spice import CircuitParameters

    fields: dict[str, Any] = {
        "vsat": args.vsat,
        "resistances": _stages("--R", args.resistances),
        "capacitances": _stages("--C", args.capacitances),
        "hysteresis": args.hysteresis,
        "noise_std": args.noise,
        "process_buffers": not args.ladder,
    }
    if args.comparator == "opamp":
        return CircuitParameters.realistic(**fields)
    return CircuitParameters(**fields)


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune spice``."""
    from relaytune.io import write_experiment
    from relaytune.signals import measure_limit_cycle
    from relaytune.spice import run_spice, write_netlist
    from relaytune.spice.run import default_spice_settings

    params = build_parameters(args)
    if args.netlist_only:
        duration, step = default_spice_settings(params)
        duration = args.duration or duration
        step = args.step or step
        path = write_netlist(params, args.netlist_only, duration=duration, max_step=step, step=step)
        summary: dict[str, Any] = {"netlist": str(path), "duration": duration, "step": step,
                                   "plant": params.plant.spec}
        if args.json:
            emit_json(summary)
        else:
            print(f"wrote {path} (run it with: ngspice -b {path.name})")
        return 0
    rec = run_spice(params, duration=args.duration, step=args.step, rng=args.seed)
    data_path, side = write_experiment(rec, args.out)
    lc = measure_limit_cycle(rec, relay_height=params.vsat)
    summary = {"out": str(data_path), "sidecar": str(side), "samples": rec.n,
               "plant": params.plant.spec, "ngspice_version": rec.metadata["ngspice_version"],
               "period": lc.period, "amplitude": lc.amplitude, "vsat": params.vsat}
    if args.json:
        emit_json(summary)
    else:
        print(f"wrote {data_path} ({rec.n} samples; period {lc.period:.6g} s, amplitude "
              f"{lc.amplitude:.6g} V at Vsat {params.vsat:g} V) and {side}")
    return 0
