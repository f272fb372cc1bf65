"""The ``relaytune`` command: one sub-command per module of :mod:`relaytune.cli`.

Each sub-command module defines ``register(subparsers)``, which adds its parser
and sets ``func`` to a callable ``(args) -> int``. Errors of the
:class:`~relaytune.exceptions.RelayTuneError` hierarchy become one line on
stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from relaytune import __version__
from relaytune.exceptions import RelayTuneError

__all__ = ["COMMANDS", "build_parser", "main"]

#: sub-command name -> module implementing it (imported lazily: ``--help`` stays fast)
COMMANDS: dict[str, str] = {
    "simulate": "relaytune.cli.simulate",
    "import-scope": "relaytune.cli.import_scope",
    "identify": "relaytune.cli.identify",
    "tune": "relaytune.cli.tune",
    "dataset": "relaytune.cli.dataset",
    "train": "relaytune.cli.train",
    "spice": "relaytune.cli.spice",
    "report": "relaytune.cli.report",
    "demo": "relaytune.cli.demo",
    "examples": "relaytune.cli.examples",
    "warmup": "relaytune.cli.warmup",
}

#: exit status for bad input or a failed analysis (argparse uses 2 for usage errors too)
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors name the sub-command and exit 2 without a traceback."""


def build_parser() -> argparse.ArgumentParser:
    """Build the full argument parser (all sub-commands)."""
    parser = _Parser(
        prog="relaytune",
        description="Relay-feedback autotuning: simulate relay experiments, measure the limit cycle, "
        "identify FOPDT/SOPDT models, tune PIDs and report the evidence.",
        epilog="Run 'relaytune COMMAND --help' for the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"relaytune {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module in COMMANDS.values():
        importlib.import_module(module).register(sub)
    return parser


def _format_warning(message: warnings.WarningMessage) -> str:
    return f"relaytune: warning: {message.message}"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    Examples
    --------
    >>> main(["--version"])  # doctest: +SKIP
    relaytune 0.1.0
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            status = int(args.func(args) or 0)
        # one line per distinct warning (analysis steps may repeat what an earlier step said)
        for line in dict.fromkeys(_format_warning(w) for w in caught):
            print(line, file=sys.stderr)
        return status
    except RelayTuneError as exc:
        print(f"relaytune {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"relaytune {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        # files that cannot be read or written: name the file, no traceback
        print(f"relaytune {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return EXIT_ERROR


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    entry_point()
