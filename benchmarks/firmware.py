"""Benchmark: identification from firmware-style relay logs, against the DF method and the last release.

A suite of heaters as firmware runs a relay autotune: an on/off relay (0/100 % output)
decided at the samples (20, 50 and 100 samples per period), a 0..300 degC ADC of 8, 10
or 12 bits, white noise of 0.5-3 % of the oscillation amplitude, a 25 degC ambient, the
test started from rest; each record is written as a plain CSV with no sidecar (a firmware
log says nothing about how its relay switched). The operating point (0 %, 25 degC) is
given, as a user knows it. Plants: FOPDT and SOPDT heaters (exact structure) and
multi-lag heaters (structure mismatch: only K is checked there).

Methods compared on the same files, in the same run:

* ``relaytune`` - ``relaytune identify FILE --model M --operating-point 0,25`` (auto);
* ``DF`` - the reference document's describing-function method with the true K given;
* ``release`` - the same command of the last release (a git worktree of `--release`,
  run in its own interpreter path), when that checkout can be made.

Targets (issue): K, T1, D within 1 % median and 2 % worst for the exact-structure plants,
K within 1 % for the others. Output: ``docs/benchmarks.md ## firmware``.

Run:  PYTHONPATH=src python benchmarks/firmware.py [--quick] [--release REF] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _doc import write_section

from relaytune.exceptions import RelayTuneError
from relaytune.identification import identify
from relaytune.io import write_experiment
from relaytune.plants import parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording

ROOT = Path(__file__).resolve().parents[1]
AMBIENT = 25.0
EXACT = {
    "fopdt": ["fopdt:K=2.5,T1=60,D=15", "fopdt:K=1.5,T1=200,D=10", "fopdt:K=4,T1=30,D=20"],
    "sopdt": ["sopdt:K=2,T1=40,D=8", "sopdt:K=3,T1=90,T2=15,D=6"],
}
MISMATCH = ["lags:K=2,T=40+12+5,D=4", "lags:K=2.5,T=25x4,D=2"]
GRID = [(20, 8, 0.03), (20, 12, 0.005), (50, 10, 0.01), (50, 8, 0.02), (100, 12, 0.005), (100, 10, 0.03)]


def heater_record(spec: str, spp: int, bits: int, noise: float, seed: int) -> tuple[Recording, float]:
    plant = parse_plant_spec(spec)
    period = 2.0 * math.pi / plant.phase_crossover()
    k = plant.static_gain
    # the setpoint where the heater runs at about 40 % on average
    setpoint = AMBIENT + 0.4 * 100.0 * k
    amp = 50.0 * k * 0.3  # a rough oscillation amplitude for the noise level
    exp = simulate_relay_experiment(
        plant, Relay.asymmetric(high=100.0, low=0.0, switching="sample"), dt=period / spp,
        duration=35.0 * period + 3.0 * sum(getattr(plant, "_time_constants", lambda: ())() or (0.0,)),
        noise_std=noise * amp, quantization=300.0 / 2**bits, setpoint=setpoint,
        operating_point=(0.0, AMBIENT), rng=seed)
    return Recording(t=exp.t, y=exp.y, u=exp.u), period


def truth(spec: str) -> dict[str, float]:
    plant = parse_plant_spec(spec)
    out = {"K": float(plant.static_gain)}
    if plant.kind in ("fopdt", "sopdt"):
        out["T1"] = float(plant.time_constant)
        out["D"] = float(plant.dead_time)
        if getattr(plant, "time_constant2", None):
            out["T2"] = float(plant.time_constant2)
    return out


def ours(path: Path, structure: str, distinct: bool) -> dict[str, float] | None:
    from relaytune.io import read_experiment

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify(read_experiment(path), model=structure, operating_point=(0.0, AMBIENT),
                           distinct_poles=distinct)
    except RelayTuneError:
        return None
    return dict(res.parameters)


def df_baseline(path: Path, structure: str, k: float) -> dict[str, float] | None:
    from relaytune.io import read_experiment

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify(read_experiment(path), model=structure, method="df", gain=k,
                           operating_point=(0.0, AMBIENT))
    except RelayTuneError:
        return None
    return dict(res.parameters)


def release_src(ref: str, where: Path) -> Path | None:
    """A checkout of `ref` (a git worktree) whose src/ the release runs from; None if impossible."""
    target = where / "release"
    run = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(target), ref],
                         capture_output=True, text=True, check=False)
    return target / "src" if run.returncode == 0 else None


def release(src: Path, path: Path, structure: str) -> dict[str, float] | None:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(src.parent / ".numba")}
    code = ("import sys, json; from relaytune.cli.main import main; "
            f"sys.exit(main(['identify', {str(path)!r}, '--model', {structure!r}, "
            "'--operating-point', '0,25', '--json']))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=600, check=False)
    if run.returncode != 0:
        return None
    try:
        return dict(json.loads(run.stdout)["parameters"])
    except (ValueError, KeyError):
        return None


def errors(est: dict[str, float] | None, ref: dict[str, float], names: tuple[str, ...]) -> dict[str, float]:
    if est is None:
        return dict.fromkeys(names, math.inf)
    return {n: 100.0 * (est.get(n, math.nan) / ref[n] - 1.0) for n in names}


def summarise(rows: list[dict], method: str, names: tuple[str, ...]) -> str:
    cells = []
    for n in names:
        vals = np.array([abs(r[method][n]) for r in rows if n in r[method]])
        if vals.size == 0:
            cells.append("-")
            continue
        fails = int(np.count_nonzero(~np.isfinite(vals)))
        finite = vals[np.isfinite(vals)]
        med = f"{np.median(finite):.2f}" if finite.size else "n/a"
        worst = f"{finite.max():.2f}" if finite.size else "n/a"
        cells.append(f"{med} / {worst}" + (f" ({fails} failed)" if fails else ""))
    return " | ".join(cells)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one plant per group, two grid points")
    ap.add_argument("--release", default="5357108",
                    help="git ref of the last release to compare with; 'none' to skip (default 5357108, "
                    "the code before the firmware work)")
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args(argv)
    grid = GRID[:2] if args.quick else GRID
    groups = {k: (v[:1] if args.quick else v) for k, v in EXACT.items()}
    mismatch = MISMATCH[:1] if args.quick else MISMATCH
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp)
        src = None if args.release == "none" else release_src(args.release, tmpd)
        rows = {"exact": [], "mismatch": []}
        n = 0
        cases = [(g, spec) for g, specs in groups.items() for spec in specs] + [("lags", s) for s in mismatch]
        for group, spec in cases:
            ref = truth(spec)
            structure = "fopdt" if group == "lags" else group
            distinct = "T2" in ref
            names = ("K",) if group == "lags" else tuple(k for k in ("K", "T1", "T2", "D") if k in ref)
            for spp, bits, noise in grid:
                n += 1
                rec, _ = heater_record(spec, spp, bits, noise, seed=n)
                path = tmpd / f"log{n}.csv"
                write_experiment(rec, path)
                (tmpd / f"log{n}.csv.json").unlink(missing_ok=True)
                path.with_suffix(".json").unlink(missing_ok=True)  # a firmware log has no sidecar
                row = {"case": f"{spec} {spp}/P {bits} bit {100 * noise:.1f} %",
                       "relaytune": errors(ours(path, structure, distinct), ref, names),
                       "DF": errors(df_baseline(path, structure, ref["K"]), ref, names)}
                if src is not None:
                    row["release"] = errors(release(src, path, structure), ref, names)
                rows["exact" if group != "lags" else "mismatch"].append(row)
                print(row["case"], {m: {k: round(v, 2) for k, v in e.items()} for m, e in row.items()
                                    if m != "case"}, flush=True)
        if src is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(src.parent)],
                           capture_output=True, check=False)
    methods = ["relaytune", "DF"] + (["release"] if src is not None else [])
    lines = [
        (f"Command: `PYTHONPATH=src python benchmarks/firmware.py{' --quick' if args.quick else ''}` "
        f"({len(rows['exact']) + len(rows['mismatch'])} records, {time.perf_counter() - t_start:.0f} s). "
        "Heaters under an on/off relay decided at the samples, 0..300 degC ADC, white noise, 25 degC "
        "ambient, from rest, plain CSV without a sidecar, operating point given; grid "
        f"(samples per period, ADC bits, noise share of the amplitude) = {grid}. Entries: median / worst "
        "|relative error| in %. DF gets the true K (its practice: a steady-state test). 'release' is the "
        f"last release ({args.release}) running the same command."),
        "",
        "Exact-structure plants (FOPDT and SOPDT heaters; target 1 % median, 2 % worst):",
        "",
        "| method | K | T1 | D |",
        "|---|---|---|---|",
    ]
    for m in methods:
        lines.append(f"| {m} | {summarise(rows['exact'], m, ('K', 'T1', 'D'))} |")
    lines += ["", "Multi-lag heaters identified as FOPDT (structure mismatch; target K within 1 %):", "",
              "| method | K |", "|---|---|"]
    for m in methods:
        if m == "DF":
            continue  # DF is given the true K
        lines.append(f"| {m} | {summarise(rows['mismatch'], m, ('K',))} |")
    lines += ["", "Per record (relaytune, signed error in %):", "", "| record | K | T1 | D |", "|---|---|---|---|"]
    for r in rows["exact"] + rows["mismatch"]:
        e = r["relaytune"]
        lines.append(f"| {r['case']} | " + " | ".join(
            f"{e[k]:+.2f}" if k in e and math.isfinite(e[k]) else ("failed" if k in e else "-")
            for k in ("K", "T1", "D")) + " |")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section("firmware", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
