"""Regenerate the sample oscilloscope exports in this folder (run from the repository root).

One acquisition (a relay test on K e^{-0.3 s}/(1 s + 1), relay +-6 V, 2500 samples at
4 ms, trigger at the centre of the screen, 8-bit vertical resolution, a little probe
noise) is written in the layout of each vendor, so the tests can check that every reader
gives the same waveform. ``PYTHONPATH=src python examples/scope/make_samples.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment

HERE = Path(__file__).parent
N, DT, T0 = 2500, 0.004, -5.0
# 8 divisions of 256 ADC codes: CH1 at 2 V/div, CH2 at 0.5 V/div
Q_U, Q_Y = 2.0 * 8 / 256, 0.5 * 8 / 256


def acquisition() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    exp = simulate_relay_experiment(FOPDT(gain=1.0, time_constant=1.0, dead_time=0.3),
                                    Relay(amplitude=6.0), dt=DT, duration=14.0, rng=1)
    rng = np.random.default_rng(20260314)
    sl = slice(1000, 1000 + N)
    u = np.round((exp.u[sl] + rng.normal(0, 0.02, N)) / Q_U) * Q_U
    y = np.round((exp.y[sl] + rng.normal(0, 0.01, N)) / Q_Y) * Q_Y
    t = T0 + DT * np.arange(N)
    return t, u, y


def eng(x: float, digits: int) -> str:
    """Keysight-style engineering notation: '-995.000E-06', '+1.5625E+00'."""
    if x == 0:
        return "+0.0E+00"
    e = int(np.floor(np.log10(abs(x)) / 3) * 3)
    m = x / 10.0**e
    return f"{m:+.{digits}f}E{e:+03d}"


def main() -> None:
    t, u, y = acquisition()
    # Rigol DS1000Z: sequence index, values with 3 significant digits, trailing commas
    rows = [f"{i},{u[i]:.2e},{y[i]:.2e}," for i in range(N)]
    (HERE / "rigol_ds1054z.csv").write_text(
        "X,CH1,CH2,Start,Increment,\n"
        f"Sequence,Volt,Volt,{T0:e},{DT:e}\n" + "\n".join(rows) + "\n", encoding="utf-8")
    # Tektronix MDO3000: key,value preamble, TIME,CH1,CH2 header, times with 8 digits
    pre = [
        "Model,MDO3024", "Firmware Version,1.26", ",",
        "Waveform Type,ANALOG,ANALOG", "Point Format,Y,Y", "Horizontal Units,s,s",
        "Horizontal Scale,1,1", "Horizontal Delay,0,0", f"Sample Interval,{DT:g},{DT:g}",
        f"Record Length,{N},{N}", "Gating,0.0% to 100.0%,0.0% to 100.0%",
        "Probe Attenuation,10,10", "Vertical Units,V,V", "Vertical Offset,0,0",
        "Vertical Scale,2,0.5", "Vertical Position,0,0", ",", ",", ",", "Label,,",
        "TIME,CH1,CH2",
    ]
    rows = [f"{t[i]:.7e},{u[i]:g},{y[i]:g}" for i in range(N)]
    (HERE / "tektronix_mdo3024.csv").write_text("\n".join(pre + rows) + "\n", encoding="utf-8")
    # Tektronix TBS1000B: one file per channel, six columns, preamble in the first two
    for ch, v, scale in (("CH1", u, 2.0), ("CH2", y, 0.5)):
        head = [
            ("Record Length", f"{N:.6e}"), ("Sample Interval", f"{DT:.6e}"),
            ("Trigger Point", f"{N // 2:.12e}"), ("", ""), ("", ""), ("", ""),
            ("Source", ch), ("Vertical Units", "V"), ("Vertical Scale", f"{scale:.6e}"),
            ("Vertical Offset", f"{0:.6e}"), ("Horizontal Units", "s"),
            ("Horizontal Scale", f"{1:.6e}"), ("Pt Fmt", "Y"), ("Yzero", f"{0:.6e}"),
            ("Probe Atten", f"{10:.6e}"), ("Model Number", "TBS1052B"),
            ("Serial Number", "C010000"), ("Firmware Version", "FV:v4.05"),
        ]
        lines = []
        for i in range(N):
            key, val = head[i] if i < len(head) else ("", "")
            lines.append(f"{key},{val},,{t[i]:.12f},{v[i]:g},")
        (HERE / f"tektronix_tbs1052b_{ch.lower()}.csv").write_text(
            "\r\n".join(lines) + "\r\n", encoding="utf-8")
    # Keysight InfiniiVision: x-axis,1,2 / second,Volt,Volt, engineering notation
    rows = [f"{eng(t[i], 6)},{eng(u[i], 4)},{eng(y[i], 4)}" for i in range(N)]
    (HERE / "keysight_dsox1204g.csv").write_text(
        "x-axis,1,2\nsecond,Volt,Volt\n" + "\n".join(rows) + "\n", encoding="utf-8")
    # generic DAQ/scope software: free preamble, blank line, header with units
    pre = ["Relay autotune bench: RC process, comparator relay", "Date,2026-03-14 10:22:05",
           f"Sample rate,{1 / DT:g} S/s", "Channels,2", "", "time (s),ch1 (V),ch2 (V)"]
    rows = [f"{t[i] - T0:.3f},{u[i]:.4f},{y[i]:.4f}" for i in range(N)]
    (HERE / "generic_daq.csv").write_text("\n".join(pre + rows) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
