"""Hypothesis strategies and checks for hostile input, shared by the fuzz tests (``tests/fuzz``).

Profiles: by default every fuzz test runs a short deterministic budget (``make test``);
``RELAYTUNE_FUZZ=long`` multiplies it by :data:`LONG_FACTOR`, draws fresh random examples
and keeps failures in hypothesis' database, for a search before a release.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
from collections.abc import Sequence

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: how many times more examples the long profile draws
LONG_FACTOR = 50
LONG = os.environ.get("RELAYTUNE_FUZZ", "").strip().lower() == "long"


def fuzz_settings(examples: int) -> settings:
    """`examples` deterministic examples, or LONG_FACTOR times as many random ones (long profile)."""
    return settings(
        max_examples=examples * LONG_FACTOR if LONG else examples,
        derandomize=not LONG,
        database=None if not LONG else settings.default.database,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                               HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
        print_blob=True,
    )


# ---------------------------------------------------------------- numbers
#: every finite magnitude double precision has, subnormals included
MAGNITUDES = st.floats(min_value=5e-324, max_value=1.7976931348623157e308,
                       allow_nan=False, allow_infinity=False)
#: a mix that reaches the edges often: extremes, near-one values, ordinary ones
WIDE_POSITIVE = st.one_of(MAGNITUDES, st.floats(1e-6, 1e6), st.sampled_from(
    [5e-324, 2.2250738585072014e-308, 1e-300, 1e-12, 0.5, 1.0, 1.0000000000000002, 2.0, 1e12,
     1e300, 1e308, 1.7976931348623157e308]))
WIDE_REAL = st.one_of(WIDE_POSITIVE, WIDE_POSITIVE.map(lambda v: -v), st.just(0.0))
#: what a user may type where a number is expected
NUMBER_TEXT = st.one_of(
    WIDE_REAL.map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e309", "-0", "0", "", " ", "1,5", "0x10", "1_000",
                     "\u00b5", "1e-400", "one", "--", "1e", "\x00", "9" * 400]),
)


# ---------------------------------------------------------------- plant specs
_KINDS = ("fopdt", "sopdt", "hopdt", "ipdt", "ifopdt", "ufopdt", "lags", "circuit", "tf", "pid",
          "", "FOPDT")
_KEYS = ("K", "T1", "T2", "D", "n", "T0", "T", "R", "C", "num", "den", "X", "")
_SPEC_VALUE = st.one_of(
    NUMBER_TEXT,
    st.builds(lambda v, k: f"{v}x{k}", st.sampled_from(["0.1", "1", "1e-9", "-1", "nan"]),
              st.sampled_from(["0", "1", "3", "40", "41", "1e3", "-2"])),
    st.builds(lambda v, u: f"{v}{u}", st.sampled_from(["1", "10", "4.7", "0"]),
              st.sampled_from(["k", "u", "m", "M", "p", "s", "ms", "Ω", "F", "q"])),
    st.lists(st.sampled_from(["1", "0", "-1", "2.5", "1e300", "nan"]), min_size=0, max_size=6).map(";".join),
)


@st.composite
def plant_specs(draw) -> str:
    """Plant spec strings, mostly well formed with hostile values, some malformed."""
    kind = draw(st.sampled_from(_KINDS))
    pairs = draw(st.lists(st.tuples(st.sampled_from(_KEYS), _SPEC_VALUE), max_size=5))
    body = ",".join(f"{k}={v}" for k, v in pairs)
    sep = draw(st.sampled_from([":", ":", ":", "", "::", " : "]))
    return f"{kind}{sep}{body}"


# ---------------------------------------------------------------- experiment files
#: time headers: mostly ones a reader must accept (units included), some it must refuse
_GOOD_T = st.sampled_from(["t", "time", "Time (s)", "t (ms)", "time[s]", "Time/us", "t_ms", "millis",
                           "micros", "t (min)"])
_HEADERS = st.one_of(
    *[_GOOD_T] * 6,
    st.sampled_from(["t [V]", "time (ticks)", "T", "", "y", "\u00b5s", "Zeit", "timestamp", "#t", "t,t"]),
)
_GOOD_U = st.sampled_from(["u", "relay", "mv", "Relay"])
_U_HEADERS = st.one_of(*[_GOOD_U] * 6, st.sampled_from(["", "y", "CH1", "u (%)", "r"]))
_GOOD_Y = st.sampled_from(["y", "pv", "PV (V)", "output"])
_Y_HEADERS = st.one_of(*[_GOOD_Y] * 6,
                       st.sampled_from(["", "u", "T_oven (\u00b0C)", "y_true", "y"]))


@st.composite
def experiment_columns(draw) -> tuple[list[str], np.ndarray]:
    """A header and a numeric table: relay-like data with hostile edits (NaN, huge, dupes, order)."""
    n = draw(st.one_of(*[st.integers(200, 1500)] * 4, st.integers(0, 60)))
    dt = draw(st.sampled_from([0.01] * 6 + [0.05, 1e-3, 1.0, 1e-9, 1e9, 0.0]))
    t = np.arange(n, dtype=float) * dt
    period = draw(st.floats(0.05, 5.0)) * max(dt, 1e-12) * 40
    phase = 2 * np.pi * t / period if period > 0 else t
    y = draw(st.floats(-1e3, 1e3)) + draw(st.sampled_from([1.0, 1e-12, 1e12, 0.0])) * np.sin(phase)
    u = np.sign(np.cos(phase) + 1e-12)
    cols = np.column_stack([t, u, y]) if n else np.zeros((0, 3))
    edits = draw(st.one_of(st.just([]), st.just([]), st.just([]), st.lists(st.tuples(
        st.sampled_from(["nan", "inf", "huge", "tiny", "dup_t", "swap_t", "neg_t", "const_y"]),
        st.integers(0, max(n - 1, 0)), st.integers(0, 2)), max_size=4)))
    for what, i, j in edits:
        if n == 0:
            break
        if what == "nan":
            cols[i, j] = np.nan
        elif what == "inf":
            cols[i, j] = np.inf
        elif what == "huge":
            cols[i, j] = 1.7e308
        elif what == "tiny":
            cols[i, j] = 5e-324
        elif what == "dup_t" and i > 0:
            cols[i, 0] = cols[i - 1, 0]
        elif what == "swap_t" and i > 0:
            cols[[i - 1, i], 0] = cols[[i, i - 1], 0]
        elif what == "neg_t":
            cols[i, 0] = -cols[i, 0]
        elif what == "const_y":
            cols[:, 2] = cols[0, 2]
    names = [draw(_HEADERS), draw(_U_HEADERS), draw(_Y_HEADERS)]
    return names, cols


@st.composite
def csv_files(draw) -> bytes:
    """A CSV experiment as bytes: delimiters, comments, units, number formats, junk appended."""
    names, cols = draw(experiment_columns())
    delim = draw(st.sampled_from([",", ";", "\t", " "]))
    fmt = draw(st.sampled_from(["{!r}", "{!r}", "{:.17g}", "{:.6g}", "{:.3g}", "{:.2e}"]))
    if delim == " ":  # a whitespace-separated file cannot have spaces in its header
        names = [n.replace(" ", "") for n in names]
    lines = [delim.join(names)]
    for row in cols:
        lines.append(delim.join(fmt.format(float(v)) for v in row))
    if draw(st.booleans()):
        comment = st.text(st.characters(blacklist_categories=("Cc", "Cs")), max_size=30)
        lines.insert(0, "# " + draw(comment))
    text = "\n".join(lines) + draw(st.sampled_from(["\n", "", "\r\n", "\n\n\n"]))
    if delim == ";" and draw(st.booleans()):
        text = text.replace(".", ",")
    data = text.encode(draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "utf-16", "cp1252"])),
                       errors="replace")
    junk = draw(st.binary(max_size=40)) if draw(st.integers(0, 6)) == 0 else b""
    cut = draw(st.integers(0, len(data))) if draw(st.integers(0, 8)) == 0 else len(data)
    return data[:cut] + junk


@st.composite
def parquet_files(draw) -> bytes:
    """A Parquet experiment: numeric, timestamp, timedelta or text time columns; sometimes cut short."""
    import pandas as pd

    names, cols = draw(experiment_columns())
    kind = draw(st.sampled_from(["float", "float", "datetime", "datetime-tz", "timedelta", "text", "int"]))
    t = cols[:, 0]
    finite = np.where(np.isfinite(t) & (np.abs(t) < 1e9), t, 0.0)
    if kind == "datetime":
        tcol = pd.Timestamp("2024-01-01") + pd.to_timedelta(finite, unit="s")
    elif kind == "datetime-tz":
        tcol = pd.Timestamp("2024-03-31T00:59:00", tz="Europe/Berlin") + pd.to_timedelta(finite, unit="s")
    elif kind == "timedelta":
        tcol = pd.to_timedelta(finite, unit="s")
    elif kind == "text":
        tcol = [repr(float(v)) for v in t]
    elif kind == "int":
        tcol = np.round(finite * 1000).astype(np.int64)
    else:
        tcol = t
    uniq = list(dict.fromkeys(n or "col" for n in names))
    uniq += [f"c{i}" for i in range(3 - len(uniq))]
    frame = pd.DataFrame({uniq[0]: tcol, uniq[1]: cols[:, 1], uniq[2]: cols[:, 2]})
    buf = io.BytesIO()
    frame.to_parquet(buf, index=False)
    data = buf.getvalue()
    if draw(st.integers(0, 5)) == 0:
        data = data[: draw(st.integers(0, len(data)))]
    return data


@st.composite
def relay_records(draw, *, heavy: bool = LONG) -> tuple[str, bytes]:
    """A plausible relay test as a firmware would log it, with hostile but legal choices.

    An FOPDT under a relay deciding at the samples (gain of either sign, offsets, noise,
    hysteresis up to the amplitude, coarse or fine sampling, time in s/ms/us/min), as CSV
    or Parquet: what the identification must either identify or refuse in one line.
    With `heavy` (the long profile) records are up to 3000 samples, the noise up to 5 % of
    K h, and K h down to 1e-9, where the identification may take minutes a record (2026:
    ``harmonic._per_cycle_spread`` on a tiny oscillation around a large offset).
    """
    import pandas as pd

    k = draw(st.sampled_from([1.0, 2.5, -1.0, 0.04, 1e3, *([1e-6] if heavy else [])]))
    t1 = draw(st.sampled_from([1.0, 5.0, 0.01, 100.0]))
    d = t1 * draw(st.sampled_from([0.1, 0.5, 1.0, 3.0, 0.0]))
    dt = t1 * draw(st.sampled_from([0.01, 0.05, 0.2, 1.0]))
    n = draw(st.sampled_from([300, 1000, 3000] if heavy else [300, 600]))
    h = draw(st.sampled_from([1.0, 50.0, *([1e-3] if heavy else [])]))
    offset_u, offset_y = draw(st.sampled_from([0.0, 50.0])), draw(st.sampled_from([0.0, 25.0, -1e4]))
    eps = abs(k) * h * draw(st.sampled_from([0.0, 0.01, 0.2, 0.99]))
    noise = abs(k) * h * draw(st.sampled_from([0.0, 0.001, 0.05] if heavy else [0.0, 0.001]))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    a = math.exp(-dt / t1)
    lag = round(d / dt)
    y = np.zeros(n)
    u = np.zeros(n)
    sign = 1.0 if k > 0 else -1.0
    state = 1.0
    for i in range(n - 1):
        e = -sign * (y[i] + noise * rng.standard_normal())
        if e > eps:
            state = 1.0
        elif e < -eps:
            state = -1.0
        u[i] = state * h
        y[i + 1] = a * y[i] + (1 - a) * k * u[i - lag] if i >= lag else a * y[i]
    u[-1] = u[-2]
    unit, scale = draw(st.sampled_from([("t", 1.0), ("t (ms)", 1e3), ("millis", 1e3), ("Time/us", 1e6),
                                        ("time (min)", 1 / 60), ("t", 1e3)]))
    frame = pd.DataFrame({unit: np.arange(n) * dt * scale, "u": u + offset_u,
                          "y": y + offset_y + noise * rng.standard_normal(n)})
    if draw(st.booleans()):
        return "run.csv", frame.to_csv(index=False, float_format="%.10g").encode()
    buf = io.BytesIO()
    frame.to_parquet(buf, index=False)
    return "run.parquet", buf.getvalue()


EXPERIMENT_FILES = st.one_of(
    st.tuples(st.just("run.csv"), csv_files()),
    st.tuples(st.just("run.parquet"), parquet_files()),
    st.tuples(st.sampled_from(["run.csv", "run.parquet", "run.txt"]), st.binary(max_size=200)),
    st.tuples(st.just("run.csv"), csv_files()),
)


# ---------------------------------------------------------------- model manifests
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
              st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=20)),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=10,
)


def manifest_paths(manifest: dict) -> list[tuple[str, ...]]:
    """Every key path of a manifest (dicts only), to pick a field to corrupt."""
    out: list[tuple[str, ...]] = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                out.append((*path, k))
                walk(v, (*path, k))

    walk(manifest, ())
    return out


def rehash(manifest: dict) -> dict:
    """Recompute ``manifest_sha256`` as documented (canonical JSON), as a careful editor would."""
    import hashlib

    body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
    try:
        text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    except ValueError:
        return manifest
    manifest["manifest_sha256"] = hashlib.sha256(text.encode("ascii")).hexdigest()
    return manifest


# ---------------------------------------------------------------- the CLI
_WARNING = "relaytune: warning: "


#: seconds one command may take before the fuzz test calls it a hang
HANG_SECONDS = 120


class _Hang(BaseException):
    """Raised by the alarm: a BaseException, so that no handler of the CLI swallows it."""


@contextlib.contextmanager
def _time_limit(seconds: int):
    import signal
    import threading

    if not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def ring(signum, frame):
        raise _Hang

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run_cli(argv: Sequence[str]) -> tuple[int, str, str]:
    """``relaytune.cli.main.main(argv)`` in process: (status, stdout, stderr); a hang fails."""
    from relaytune.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with _time_limit(HANG_SECONDS), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(list(argv))
    except _Hang:
        raise AssertionError(f"relaytune {' '.join(map(repr, argv))} did not finish in "
                             f"{HANG_SECONDS} s") from None
    return status, out.getvalue(), err.getvalue()


def assert_clean_exit(status: int, err: str, command: str, argv: Sequence[str] = ()) -> None:
    """Exit 0 or 2, never 1 or 3; no traceback; on error exactly one error line after any warnings."""
    shown = f"relaytune {' '.join(map(repr, argv))}"
    assert "Traceback" not in err, f"{shown}: traceback\n{err}"
    assert "internal error" not in err, f"{shown}: reached the internal-error handler\n{err}"
    assert status in (0, 2), f"{shown}: exit {status}\n{err}"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if not ln.startswith(_WARNING)]
    if status == 2:
        assert len(errors) == 1, f"{shown}: {len(errors)} non-warning lines on error\n{err}"
        assert errors[0].startswith(f"relaytune {command}: error: "), f"{shown}: {errors[0]!r}"
        assert re.search(r"\S", errors[0][len(f'relaytune {command}: error: '):]), shown
    else:
        assert not errors, f"{shown}: exit 0 with output on stderr\n{err}"


def finite(values: Sequence[float]) -> bool:
    return all(isinstance(v, float) and math.isfinite(v) for v in values)
