"""The live-acquisition file: what it holds is what was recorded, in whole lines."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from relaytune.hardware.recorder import ExperimentStream
from relaytune.io import read_experiment


def test_a_torn_last_line_is_cut_and_the_count_is_the_file_s(tmp_path):
    s = ExperimentStream(tmp_path / "run.csv", {"rig": "test"})
    t = np.arange(50) * 0.1
    s.append(t, np.sign(np.sin(t)), np.sin(t))
    # Ctrl-C in the middle of a write: part of a line reached the file, and the count missed it
    os.write(s._fd, b"5.0,1.0,0.9")
    s.samples += 7
    assert s.seal() == 50
    assert (tmp_path / "run.partial.csv").read_bytes().endswith(b"\n")
    path, _ = s.finish({"rig": "test", "samples": s.samples})
    frame = pd.read_csv(path)
    assert len(frame) == 50
    assert np.array_equal(frame["y"].to_numpy(), np.sin(t))
    assert read_experiment(path, check_clipping=False).n == 50
