"""``relaytune report``: one self-contained HTML page with all the evidence from a relay experiment."""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

from relaytune.cli._common import emit_json, positive_float
from relaytune.cli._identify_options import (
    add_identify_options,
    add_recording_options,
    identify_kwargs,
    measure_kwargs,
    read_recording,
)
from relaytune.cli._registry import summary
from relaytune.exceptions import DataWarning, InvalidParameterError

__all__ = ["register", "run"]



def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``report`` parser to the sub-command set."""
    from relaytune.identification import STRUCTURES

    p = sub.add_parser(
        "report", help=summary("report"),
        description="Measure the limit cycle, identify a model by every method (ML included when "
        "installed), tune by every rule with predicted metrics and margins, and write one "
        "self-contained HTML page (figures embedded, no network) plus the figures as PNGs.",
    )
    p.add_argument("file", help="recorded experiment (CSV or Parquet, with its JSON sidecar if any)")
    p.add_argument("--out", default="report.html", metavar="HTML",
                   help="the HTML file to write; default report.html")
    p.add_argument("--png-dir", default=None, metavar="DIR",
                   help="directory for the PNG figures (created; a folder holding other files is refused, "
                   "never written into); default <stem>_figures/ beside the HTML")
    p.add_argument("--figures", default=None, metavar="F1,F2,...",
                   help="figures to include: data, limit_cycle, waveforms, nyquist, bode, step, "
                   "closed_loop, closed_loop_load; default all")
    p.add_argument("--units", default=None, metavar="y=UNIT,u=UNIT",
                   help="units of the output and input for axes and tables, e.g. 'y=°C,u=%%' "
                   "(default: the sidecar's \"units\", else units in the column headers, else a.u.; "
                   "time is always s)")
    p.add_argument("--plant", default=None, metavar="SPEC",
                   help="the true plant when known (simulation), e.g. 'fopdt:K=1,T1=10,D=1': every "
                   "tuning is also checked on it")
    p.add_argument("--controller", choices=("pid", "pi"), default="pid", help="default pid")
    p.add_argument("--ms-target", type=positive_float, default=1.6, metavar="MS",
                   help="robustness target of the recommendation (max sensitivity); default 1.6")
    p.add_argument("--methods", default=None, metavar="M1,M2,...",
                   help="identification methods; default df,exact,harmonic,fit,auto,ml")
    p.add_argument("--rules", default=None, metavar="R1,R2,...",
                   help="tuning rules (see 'relaytune tune --help'); default all; auto always included")
    add_recording_options(p)
    add_identify_options(p, model_choices=tuple(STRUCTURES), model_default="fopdt",
                         model_help="model structure; default fopdt", method=False)
    p.add_argument("--json", action="store_true",
                   help="print the analysis as one JSON object instead of the table "
                   "(schema: docs/report-json.md)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (the bar goes to stderr; stdout stays clean)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune report``."""
    from relaytune.io import check_output
    from relaytune.plants import parse_plant_spec
    from relaytune.reports import ANALYSIS_METHODS, analyze_experiment, render_report
    from relaytune.reports.demo import format_summary
    from relaytune.reports.figures import FIGURES
    from relaytune.reports.html import check_figure_dir
    from relaytune.reports.progress import ProgressBar, analysis_steps
    from relaytune.reports.report_json import report_dict
    from relaytune.reports.units import parse_units, with_units
    from relaytune.tuning import RULES

    out = Path(args.out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise InvalidParameterError(f"`--out` must name an .html file; got {args.out!r}.")
    check_output(out, name="--out", inputs=[args.file])  # its folder is created, as by every command
    check_figure_dir(Path(args.png_dir) if args.png_dir else out.with_name(f"{out.stem}_figures"))
    plant = parse_plant_spec(args.plant) if args.plant else None
    units = parse_units(args.units) if args.units else {}
    methods = ANALYSIS_METHODS
    if args.methods:
        methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    figures = tuple(FIGURES)
    if args.figures is not None:
        from relaytune._validation import check_choice

        figures = tuple(check_choice("--figures", f.strip(), FIGURES)
                        for f in args.figures.split(",") if f.strip())
    rules = None
    if args.rules:
        rules = tuple(r.strip() for r in args.rules.split(",") if r.strip())
    rec, read_notes = read_recording(args, args.file)
    for note in read_notes:  # the report's own warnings start at the analysis: say these here
        warnings.warn(note, DataWarning, stacklevel=1)
    if units:
        rec = with_units(rec, units)
    n_rules = len(RULES) if rules is None else len({"auto", *rules})
    bar = ProgressBar(analysis_steps(methods, n_rules, true_plant=plant is not None,
                                     figures=len(figures)),
                      enabled=not args.no_progress, desc="relaytune report")
    try:
        ident = identify_kwargs(args)
        measure = measure_kwargs(args)
        analysis = analyze_experiment(rec, model=args.model, true_plant=plant, gain=args.gain,
                                      relay_height=args.relay_height, hysteresis=args.hysteresis,
                                      methods=methods, rules=rules, controller=args.controller,
                                      ms_target=args.ms_target, progress=bar,
                                      operating_point=measure["operating_point"],
                                      switching=measure["switching"],
                                      settle_tolerance=measure["settle_tolerance"],
                                      min_cycles=measure["min_cycles"], pid=ident["pid"],
                                      distinct_poles=ident["distinct_poles"])
        page = render_report(analysis, figures=figures, progress=bar)
        path, pngs = page.write(out, png_dir=args.png_dir)
    finally:
        bar.close()
    if args.json:
        emit_json(report_dict(analysis, report=path, figures=pngs, warnings=page.warnings))
    else:
        print(format_summary(analysis, warnings=page.warnings))
        figdir = pngs[0].parent if pngs else None
        print(f"\nreport:  {path}" + (f"\nfigures: {figdir}/ ({len(pngs)} PNG)" if figdir else ""))
    return 0
