"""The committed unrolled kernels are exactly what their generator writes."""

from __future__ import annotations

from pathlib import Path

from relaytune._engine import _generate


def test_generated_lean_kernels_are_up_to_date():
    committed = (Path(_generate.__file__).with_name("_lean.py")).read_text()
    assert committed == _generate.source(), "run: python -m relaytune._engine._generate"
    # one unrolled function per state count, the dispatcher covering all of them
    for n in range(2, _generate.MAX_N + 1):
        assert f"def lean{n}(" in committed
        assert f"    elif n == {n}:" in committed or n == 2


def test_generator_check_mode_reports_up_to_date(capsys, monkeypatch):
    monkeypatch.setattr("sys.argv", ["_generate", "--check"])
    assert _generate.main() == 0
    assert "up to date" in capsys.readouterr().out
