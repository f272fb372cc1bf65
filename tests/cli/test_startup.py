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


def loaded_by_import(code: str) -> set[str]:
    run = subprocess.run([sys.executable, "-c", (f"{code}\nimport json, sys\n"
                          "print(json.dumps(sorted(m.split('.')[0] for m in sys.modules)))")],
                         capture_output=True, text=True, check=True, timeout=120)
    return set(json.loads(run.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("code", [
    "import relaytune.plants",
    "import relaytune.relay",
    # building plants and relays, naming kernels and estimating a first run compile nothing
    ("from relaytune.plants import FOPDT, parse_plant_spec\n"
    "from relaytune.relay import KERNELS, PID, Relay, simulation_kernels\n"
    "plant = parse_plant_spec('fopdt:K=1,T1=10,D=1')\n"
    "assert simulation_kernels(plant, Relay(), pid=PID(kp=1, ki=0, kd=0)) == ('zoh-1', 'loop-1')\n"
    "assert FOPDT(1.0, 2.0, 0.5).static_gain == 1.0"),
])
def test_plants_and_relays_import_numba_only_when_a_kernel_runs(code):
    mods = loaded_by_import(code)
    assert "numpy" in mods
    assert "numba" not in mods


def test_a_simulation_imports_numba():
    # the other side of the check above: the sys.modules probe does see numba when it is used
    mods = loaded_by_import("from relaytune.plants import FOPDT, simulate_response\n"
                            "import numpy as np\n"
                            "simulate_response(FOPDT(1.0, 2.0, 0.5), np.arange(5.0), np.ones(5))")
    assert "numba" in mods
