"""The command line's error contract: one line, the right exit status, warnings kept, never a traceback."""

from __future__ import annotations

import warnings

import pytest

from relaytune.cli import simulate
from relaytune.cli.main import EXIT_ERROR, EXIT_INTERNAL, ISSUES_URL, main
from relaytune.exceptions import DataWarning, InvalidParameterError


@pytest.mark.parametrize(("argv", "line"), [
    (["identify", "--amplitude", "1", "--bogus"],
     "relaytune identify: error: unrecognized arguments: --bogus (see 'relaytune identify --help')"),
    (["simulate", "--out", "x.csv"],
     ("relaytune simulate: error: the following arguments are required: --plant "
     "(see 'relaytune simulate --help')")),
    (["simulate", "--plant", "fopdt:K=1,T1=1,D=1", "--dt", "-1", "--out", "x.csv"],
     "relaytune simulate: error: argument --dt: must be > 0, got '-1' (see 'relaytune simulate --help')"),
    (["nonsense"], None),
])
def test_usage_errors_are_one_line_without_the_usage_block(capsys, argv, line):
    assert main(argv) == EXIT_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # argparse would print 7-9 lines of usage first
    assert "usage:" not in err[0]
    if line is not None:
        assert err == [line]
    else:
        assert err[0].startswith("relaytune: error: argument COMMAND: invalid choice: 'nonsense'")


def test_a_bug_is_one_line_with_exit_3_and_a_report_hint(capsys, monkeypatch):
    def broken(args):
        return 1 // 0

    monkeypatch.setattr(simulate, "run", broken)
    monkeypatch.delenv("RELAYTUNE_DEBUG", raising=False)
    assert main(["simulate", "--plant", "fopdt:K=1,T1=1,D=1", "--out", "x.csv"]) == EXIT_INTERNAL
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        ("relaytune simulate: internal error (ZeroDivisionError: integer division or modulo by zero); this "
        f"is a bug in relaytune: please report it with the command line at {ISSUES_URL} "
        "(RELAYTUNE_DEBUG=1 shows the traceback)")
    ]
    monkeypatch.setenv("RELAYTUNE_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        main(["simulate", "--plant", "fopdt:K=1,T1=1,D=1", "--out", "x.csv"])


def test_warnings_before_an_error_are_kept_once_each_and_before_it(capsys, monkeypatch):
    def warns_then_fails(args):
        for _ in range(3):  # an analysis step repeating what an earlier one said
            warnings.warn("the record is short", DataWarning, stacklevel=1)
        warnings.warn("the relay switched at the samples", DataWarning, stacklevel=1)
        raise InvalidParameterError("`--dt` must be finer; got 5.")

    monkeypatch.setattr(simulate, "run", warns_then_fails)
    assert main(["simulate", "--plant", "fopdt:K=1,T1=1,D=1", "--out", "x.csv"]) == EXIT_ERROR
    assert capsys.readouterr().err.strip().splitlines() == [
        "relaytune: warning: the record is short",
        "relaytune: warning: the relay switched at the samples",
        "relaytune simulate: error: `--dt` must be finer; got 5.",
    ]
