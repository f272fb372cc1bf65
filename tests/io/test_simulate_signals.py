"""`relaytune simulate` stopped by SIGTERM or Ctrl-C while it writes: one line, the earlier run kept, nothing left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from process_helpers import wait_until

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")



@pytest.mark.parametrize(("how", "status", "line"), [
    ("SIGTERM", 143, "relaytune simulate: terminated"),
    ("SIGINT-group", 130, "relaytune simulate: interrupted"),  # Ctrl-C in a terminal
])
def test_signal_during_the_write_keeps_the_earlier_run_and_leaves_no_temporary(tmp_path, how, status, line):
    out = tmp_path / "run.csv"
    side = tmp_path / "run.csv.json"
    out.write_text("t,u,y\n0,1,0\n")  # an earlier run, byte for byte afterwards
    side.write_text('{"earlier": true}')
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    # 2 M samples: the CSV takes seconds to format, so the signal lands inside the write
    proc = subprocess.Popen(
        [sys.executable, "-m", "relaytune.cli.main", "simulate", "--plant", "fopdt:K=1,T1=5,D=1",
         "--dt", "0.001", "--duration", "2000", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    try:
        writing = wait_until(lambda: len(list(tmp_path.iterdir())) > 2, 120)
        assert writing, "no temporary file ever appeared"
        time.sleep(0.2)
        if how == "SIGINT-group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        code = proc.wait(timeout=30)
        took = time.monotonic() - t0
        err = proc.stderr.read().strip().splitlines()
        assert code == status, err
        assert err == [line]  # no traceback
        assert took < 5, f"took {took:.1f} s to stop"
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
