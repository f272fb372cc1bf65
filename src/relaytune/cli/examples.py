"""``relaytune examples``: the reference's Examples 1-4, its printed numbers beside ours."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from relaytune.cli._common import emit_json
from relaytune.cli._registry import summary

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``examples`` parser to the sub-command set."""
    p = sub.add_parser(
        "examples", help=summary("examples"),
        description="Recompute the reference's Examples 1-4 from their printed (A, T, h): its own "
        "formulas, the consistent describing-function inversion, the exact relations and the ML "
        "path when installed, beside the printed models, with the discrepancies found.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--no-ml", action="store_true", help="skip the ML path")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune examples``."""
    from relaytune.reports.examples import format_examples, reproduce_examples

    results = reproduce_examples(with_ml=not args.no_ml)
    if args.json:
        emit_json({"examples": [r.to_dict() for r in results]})
    else:
        sys.stdout.write(format_examples(results))
    return 0
