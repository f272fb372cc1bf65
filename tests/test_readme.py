"""Every command block of the README runs as pasted, in order, in an empty folder.

The fenced ``bash`` and ``python`` blocks of README.md are extracted and run one after the other
in one temporary folder (holding a copy of ``examples/``, which the README says the commands are
run beside), with the installed ``relaytune`` first on PATH. A block preceded by an HTML comment
``<!-- readme-test: skip (why) -->`` is not run (the set-up commands themselves, a real serial
port). A block that runs ``relaytune spice`` needs ngspice and is skipped, with the usual one-line
reason, where ngspice is absent (in CI it must be present).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: seconds one block may take (the longest is the small ML dataset and training)
BLOCK_TIMEOUT = 600

_FENCE = re.compile(r"(<!--\s*readme-test:\s*skip[^>]*-->\s*\n)?```(bash|python)\n(.*?)```", re.DOTALL)


def readme_blocks() -> list[tuple[int, str, str, bool]]:
    """``(line, language, code, skipped)`` of every bash/python block, in order."""
    text = README.read_text(encoding="utf-8")
    out = []
    for m in _FENCE.finditer(text):
        line = text.count("\n", 0, m.start(2)) + 1
        out.append((line, m.group(2), m.group(3), m.group(1) is not None))
    return out


def test_readme_has_runnable_blocks():
    blocks = readme_blocks()
    assert sum(1 for b in blocks if not b[3]) >= 8
    # the quickstart's two commands are in the README (and are the ones not run here)
    assert any("make demo" in code and skipped for _, _, code, skipped in blocks)


@pytest.mark.slow
def test_readme_commands_run_as_pasted(tmp_path):
    from conftest import missing_tools

    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["MPLBACKEND"] = "Agg"
    skipped = []
    for line, lang, code, skip in readme_blocks():
        if skip:
            continue
        if "relaytune spice" in code and missing_tools("spice"):
            if os.environ.get("RELAYTUNE_REQUIRE_TOOLS") == "1":
                pytest.fail(f"README.md:{line} needs ngspice (RELAYTUNE_REQUIRE_TOOLS=1)")
            skipped.append(line)
            continue
        argv = ["bash", "-e", "-o", "pipefail", "-c", code] if lang == "bash" else [sys.executable, "-c", code]
        run = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=BLOCK_TIMEOUT, check=False)
        assert run.returncode == 0, (
            f"README.md:{line} ({lang}) failed with status {run.returncode}:\n{code}\n"
            f"--- stdout ---\n{run.stdout[-3000:]}\n--- stderr ---\n{run.stderr[-3000:]}"
        )
        assert "Traceback" not in run.stderr, f"README.md:{line} printed a traceback:\n{run.stderr}"
    if skipped:
        pytest.skip(f"ngspice not on PATH; README blocks at lines {skipped} not run "
                    "(apt-get install ngspice)")
