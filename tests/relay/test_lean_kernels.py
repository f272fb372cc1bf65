"""The committed unrolled kernels are exactly what their generator writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_generated_lean_kernels_are_up_to_date():
    spec = importlib.util.spec_from_file_location("make_lean_kernels",
                                                  ROOT / "scripts" / "make_lean_kernels.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    committed = (ROOT / "src" / "relaytune" / "_lean_kernels.py").read_text()
    assert committed == gen.source(), "run: python scripts/make_lean_kernels.py"
    # one unrolled function per state count, the dispatcher covering all of them
    for n in range(2, gen.MAX_N + 1):
        assert f"def lean{n}(" in committed
        assert f"    elif n == {n}:" in committed or n == 2
