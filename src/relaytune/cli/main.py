"""The ``relaytune`` command: one sub-command per module of :mod:`relaytune.cli`.

Only the module of the command being run is imported (``relaytune --help`` imports
none: the names and one-line help come from :mod:`relaytune.cli._registry`), so
start-up does not grow with the library. Each sub-command module defines
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``(args) -> int``.

Exit status: 0 success; 2 bad input, a usage error or a failed analysis (one line
on stderr, never a traceback); 3 an internal error (a bug: one line asking for a
report; ``RELAYTUNE_DEBUG=1`` shows the traceback); 130 interrupted (Ctrl-C);
143 terminated (SIGTERM). Warnings are printed once each, also when an error
follows them.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import signal
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from relaytune import __version__
from relaytune.cli._registry import COMMANDS
from relaytune.exceptions import RelayTuneError

__all__ = ["EXIT_ERROR", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_TERMINATED", "build_parser", "main"]

#: exit status for bad input, a usage error or a failed analysis
EXIT_ERROR = 2
#: exit status for a bug: an exception relaytune did not raise on purpose
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
ISSUES_URL = "https://github.com/relaytune/relaytune/issues"


#: a value that starts with a minus but is numbers, not an option: ``-5``, ``-1e-3``, ``-100,100``
_NEGATIVE_VALUES = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,\s*-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, naming the command and its --help.

    ``--relay-levels -100,100`` is a value, as ``--gain -2`` is: argparse's own test for a
    negative number knows no comma-separated pairs (no option of ours looks like a number).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_VALUES

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that temporary files are removed on the way out."""


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command named in `argv`: its first word (top-level options take no value)."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser, with the full parser of `command` only (the others listed).

    Parameters
    ----------
    command : str, optional
        The sub-command whose module is imported and whose options are added;
        None lists every command with its one-line help and imports none.

    Examples
    --------
    >>> p = build_parser()
    >>> sorted(p._subparsers._group_actions[0].choices)[:3]
    ['acquire', 'dataset', 'demo']
    """
    parser = _Parser(
        prog="relaytune",
        description="Relay-feedback autotuning: simulate relay experiments, measure the limit cycle, "
        "identify FOPDT/SOPDT models, tune PIDs and report the evidence.",
        epilog="Run 'relaytune COMMAND --help' for the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"relaytune {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, cmd in COMMANDS.items():
        if name == command:
            importlib.import_module(cmd.module).register(sub)
        else:
            sub.add_parser(name, help=cmd.summary, add_help=False)
    return parser


def _subcommand_parser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    """The parser of sub-command `name` (argparse keeps the sub-parsers in a private action)."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def _format_warning(message: warnings.WarningMessage) -> str:
    return f"relaytune: warning: {message.message}"


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Turn SIGTERM into an exception for the duration, so cleanup handlers run."""

    def handler(signum: int, frame: Any) -> None:
        raise _Terminated

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (an embedding application): leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    Examples
    --------
    >>> main(["--version"])  # doctest: +SKIP
    relaytune 0.1.0
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    parser = build_parser(command)
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # name the sub-command whose options these are not
            _subcommand_parser(parser, args.command).error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # --help, --version and usage errors
        return int(exc.code or 0) if isinstance(exc.code, int) else EXIT_ERROR
    name = f"relaytune {args.command}"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status, message = _run(args, name)
    # one line per distinct warning (analysis steps may repeat what an earlier step said),
    # kept when an error ends the command: they often say why
    for line in dict.fromkeys(_format_warning(w) for w in caught):
        print(line, file=sys.stderr)
    if message:
        print(message, file=sys.stderr)
    return status


def _run(args: argparse.Namespace, name: str) -> tuple[int, str]:
    """Run the parsed command; return its exit status and the line to print on failure."""
    try:
        with _sigterm_raises():
            return int(args.func(args) or 0), ""
    except RelayTuneError as exc:
        return EXIT_ERROR, f"{name}: error: {exc}"
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED, f"{name}: interrupted"
    except _Terminated:
        return EXIT_TERMINATED, f"{name}: terminated"
    except OSError as exc:
        # files that cannot be read or written: name the file, no traceback
        where = f": {exc.filename}" if exc.filename else ""
        return EXIT_ERROR, f"{name}: error: {exc.strerror or exc}{where}"
    except Exception as exc:
        if os.environ.get("RELAYTUNE_DEBUG") == "1":
            raise
        return EXIT_INTERNAL, (
            f"{name}: internal error ({type(exc).__name__}: {exc}); this is a bug in relaytune: "
            f"please report it with the command line at {ISSUES_URL} (RELAYTUNE_DEBUG=1 shows the "
            "traceback)")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
