"""Benchmark: how long the ``relaytune`` commands a new user types take, cold and warm.

Every row runs the real installed command in a fresh process (as a user does) and reports
the wall time and the CPU time of the process and its children, median of ``--repeat`` runs.
The baseline in the same run is ``python -c "import numpy"``: the least any numerical Python
command can cost on this machine, so the ratio column is comparable across machines and loads.

Cold rows run with an empty ``NUMBA_CACHE_DIR`` (nothing compiled yet: the first run after an
install); warm rows with the cache the cold row filled. The identification rows use a record
written by ``relaytune simulate`` at its default sampling (30 cycles of an FOPDT).

Run:  PYTHONPATH=src python benchmarks/cli.py [--repeat 3] [--skip-demo] [--out docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: (row label, target in seconds or None) for the table; the commands are built in `_rows`
TARGETS = {
    "relaytune --help": 0.3,
    "relaytune --version": 0.3,
    "identify --amplitude --period --method df --json": 1.0,
    "identify run.csv (warm)": 2.0,
    "first simulate (empty cache, compiles)": 20.0,
    "simulate (warm)": None,
    "demo (warm)": 10.0,
    "demo (cold: empty cache)": 30.0,
}


def _relaytune() -> list[str]:
    exe = shutil.which("relaytune", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "relaytune.cli.main"]


def _timed(cmd: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float]:
    """Wall and CPU seconds (user + system of the child) of one run; fails loudly on exit != 0."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _median(cmd: list[str], env: dict[str, str], cwd: Path, repeat: int) -> tuple[float, float]:
    runs = [_timed(cmd, env, cwd) for _ in range(repeat)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per warm row (median); default 3")
    ap.add_argument("--skip-demo", action="store_true", help="leave out the two demo rows")
    ap.add_argument("--out", default=None, help="write the table into this markdown file's ## cli section")
    args = ap.parse_args()
    rt = _relaytune()
    rows: list[tuple[str, float, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cold_cache, warm_env = work / "numba-cold", dict(os.environ)
        env_cold = {**os.environ, "NUMBA_CACHE_DIR": str(cold_cache)}
        warm_env["NUMBA_CACHE_DIR"] = str(cold_cache)  # filled by the cold row
        base = _median([sys.executable, "-c", "import numpy"], warm_env, work, args.repeat)
        rows.append(('baseline: python -c "import numpy"', *base))
        rows.append(("relaytune --help", *_median([*rt, "--help"], warm_env, work, args.repeat)))
        rows.append(("relaytune --version", *_median([*rt, "--version"], warm_env, work, args.repeat)))
        rows.append(("identify --amplitude --period --method df --json",
                     *_median([*rt, "identify", "--amplitude", "0.2", "--period", "5.4", "--relay-height", "1",
                               "--gain", "1", "--method", "df", "--json"], warm_env, work, args.repeat)))
        simulate = [*rt, "simulate", "--plant", "fopdt:K=1,T1=5,D=1", "--out", "run.csv"]
        rows.append(("first simulate (empty cache, compiles)", *_timed(simulate, env_cold, work)))
        rows.append(("simulate (warm)", *_median(simulate, warm_env, work, args.repeat)))
        rows.append(("identify run.csv (warm)", *_median([*rt, "identify", "run.csv"], warm_env, work,
                                                         args.repeat)))
        if not args.skip_demo:
            demo_cold = {**os.environ, "NUMBA_CACHE_DIR": str(work / "numba-demo")}
            rows.append(("demo (cold: empty cache)", *_timed([*rt, "demo", "--out", "d0"], demo_cold, work)))
            rows.append(("demo (warm)", *_median([*rt, "demo", "--out", "d1"], demo_cold, work,
                                                 max(1, args.repeat - 1))))
    text = _table(rows, base[0], args.repeat)
    print(text)
    if args.out:
        from _doc import write_section

        write_section("cli", _section(text), Path(args.out))


def _table(rows: list[tuple[str, float, float]], base_wall: float, repeat: int) -> str:
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out = [f"{cores} cores, load average {load:.1f} at the end; warm rows: median of {repeat} runs",
           "", f"{'command':<50} {'wall s':>8} {'cpu s':>8} {'x numpy':>8} {'target s':>9} {'met':>4}"]
    for label, wall, cpu in rows:
        target = TARGETS.get(label)
        met = "" if target is None else ("yes" if wall <= target else "NO")
        tgt = "" if target is None else f"{target:g}"
        out.append(f"{label:<50} {wall:8.2f} {cpu:8.2f} {wall / base_wall:8.1f} {tgt:>9} {met:>4}")
    return "\n".join(out)


def _section(table: str) -> str:
    return ("What a new user's commands cost, each in a fresh process as typed (`benchmarks/cli.py`). "
            "Baseline in the same run: `python -c \"import numpy\"`. Cold = empty numba cache "
            "(`NUMBA_CACHE_DIR`), the first run after an install; warm = the cache that run filled. "
            "CPU is user + system time of the command and its children.\n\n```\n" + table + "\n```\n")


if __name__ == "__main__":
    main()
