"""`relaytune dataset --jobs 2` stopped by SIGTERM, Ctrl-C or SIGKILL: no worker outlives it, no file left."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from process_helpers import wait_until

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")


def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text.rsplit(")", 1)[1].split()  # [state, ppid, ...]


def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None and int(st[1]) == pid:
                kids.append(int(d.name))
    return kids


def _running(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")



@pytest.mark.parametrize(("how", "status", "line"), [
    ("SIGTERM", 143, "relaytune dataset: terminated"),
    ("SIGINT-group", 130, "relaytune dataset: interrupted"),  # Ctrl-C in a terminal: every process
    ("SIGKILL", -9, None),
])
def test_stopping_the_parent_ends_both_workers_and_leaves_no_file(tmp_path, how, status, line):
    out = tmp_path / "d.parquet"
    proc = subprocess.Popen(
        [sys.executable, "-m", "relaytune.cli.main", "dataset", "--n", "20000", "--jobs", "2",
         "--no-progress", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    try:
        assert wait_until(lambda: len(_children(proc.pid)) >= 2, 120), "the workers never started"
        workers = _children(proc.pid)
        time.sleep(0.5)  # mid-chunk
        if how == "SIGINT-group":
            import os

            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(getattr(signal, how))
        t0 = time.monotonic()
        code = proc.wait(timeout=20)
        took = time.monotonic() - t0
        err = proc.stderr.read().strip().splitlines()
        assert code == status, err
        if status > 0:
            assert took < 5, f"took {took:.1f} s to stop"
            assert err == [line]  # no traceback from the parent or the workers
        assert wait_until(lambda: not any(_running(w) for w in workers), 5), "a worker kept running"
        assert list(tmp_path.iterdir()) == []
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
