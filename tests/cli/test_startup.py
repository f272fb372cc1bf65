"""Start-up does not grow with the library: --help and --version import no heavy dependency.

Each command line runs in a fresh interpreter (imports are process-wide); the test reads
``sys.modules`` after ``main`` returns.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numpy", "scipy", "pandas", "numba", "sklearn", "matplotlib", "control", "xgboost")


def loaded_after(argv: list[str]) -> tuple[int, set[str]]:
    code = ("import json, sys\n"
            "from relaytune.cli.main import main\n"
            f"status = main({argv!r})\n"
            "print(json.dumps([status, sorted(m.split('.')[0] for m in sys.modules)]))\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         timeout=120)
    status, names = json.loads(run.stdout.strip().splitlines()[-1])
    return status, set(names)


@pytest.mark.parametrize("argv", [["--help"], ["--version"], []])
def test_top_level_imports_nothing_heavy(argv):
    status, mods = loaded_after(argv)
    assert status in (0, 2)
    assert not mods & set(HEAVY), sorted(mods & set(HEAVY))


def test_a_command_imports_only_what_it_needs():
    # the identify command from values: numpy, no pandas, numba, scikit-learn, matplotlib
    status, mods = loaded_after(["identify", "--amplitude", "0.0655", "--period", "2.5988",
                                 "--relay-height", "6", "--gain", "1", "--method", "df", "--json"])
    assert status == 0
    assert "numpy" in mods
    assert not mods & {"pandas", "numba", "sklearn", "matplotlib", "xgboost"}, \
        sorted(mods & {"pandas", "numba", "sklearn", "matplotlib", "xgboost"})
