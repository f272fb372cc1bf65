"""Helpers of the rig tests (tests/hardware): paths and the command line in a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[1] / "firmware"
VECTORS = FIRMWARE / "tests" / "protocol_vectors.txt"


def cli_env() -> dict[str, str]:
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def run_cli(*args: str, timeout: float = 180.0, **kw) -> subprocess.CompletedProcess:
    """`relaytune ARGS` in a fresh interpreter (the real command, as a user runs it)."""
    return subprocess.run([sys.executable, "-m", "relaytune.cli.main", *args], capture_output=True,
                          text=True, timeout=timeout, env=cli_env(), check=False, **kw)


def cli_process(*args: str, **kw) -> subprocess.Popen:
    """`relaytune ARGS` started in the background (to interrupt or kill it)."""
    return subprocess.Popen([sys.executable, "-m", "relaytune.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=cli_env(), **kw)


def sidecar(path: Path) -> dict:
    """The JSON sidecar of an experiment file (wherever relaytune.io puts it)."""
    from relaytune.io import sidecar_path

    return json.loads(sidecar_path(path).read_text())
