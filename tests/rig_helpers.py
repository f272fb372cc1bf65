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


def run_cli_on_a_terminal(*args: str, timeout: float = 180.0) -> tuple[int, str, str]:
    """`relaytune ARGS` with stderr on a pseudo-terminal (as in a user's shell): (status,
    stdout, what the terminal received)."""
    import pty
    import threading

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "relaytune.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=slave, text=True, env=cli_env())
    os.close(slave)
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the last writer has gone
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        out, _ = proc.communicate(timeout=timeout)
    finally:
        reader.join(timeout=10)
        os.close(master)
    return proc.returncode, out, b"".join(chunks).decode("utf-8", "replace")
