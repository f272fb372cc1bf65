"""The report's figures drawn to PNG, in two processes where the platform forks.

Drawing is most of a report's time (matplotlib lays out text and ticks in Python,
under the GIL, so threads do not help), and the figures are independent. On Linux
a forked child inherits the analysis and matplotlib's loaded fonts for free (no
pickling, no imports), draws its share and sends the PNG bytes back through a pipe
while the parent draws the rest. Anything unexpected from the child (it dies, stops
sending or cannot fork) falls back to drawing the missing figures in the parent:
parallelism never costs the user a figure. A figure that cannot be drawn is reported
by name, as in a serial run; the PNGs are byte-identical to serial ones.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from relaytune._validation import check_int
from relaytune.exceptions import RelayTuneError
from relaytune.reports.figures import FIGURES

__all__ = ["render_figures"]

#: relative drawing cost of each figure (CPU seconds of the demo's, warm), for the split
COST: dict[str, float] = {"data": 1.2, "limit_cycle": 0.85, "waveforms": 0.6, "nyquist": 0.7,
                          "bode": 1.1, "step": 0.5, "closed_loop": 2.8, "closed_loop_load": 2.0}
#: seconds without news from the child before the parent draws its figures itself
CHILD_TIMEOUT = 60.0

#: errors a figure may raise from odd data; they cost that figure, never the report
FIGURE_ERRORS = (RelayTuneError, ValueError, ArithmeticError, RuntimeError, LookupError, TypeError,
                 np.linalg.LinAlgError)


def _draw(analysis: Any, name: str, dpi: int) -> tuple[bytes | None, str | None]:
    """``(png, None)`` or ``(None, 'Error: message')`` for one figure."""
    try:
        fig = FIGURES[name](analysis)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        return buf.getvalue(), None
    except FIGURE_ERRORS as exc:
        return None, f"{type(exc).__name__}: {exc}"


def _child(conn: Any, analysis: Any, names: Sequence[str], dpi: int) -> None:
    """Draw `names` and send ``(name, png, error)`` for each, then ``None``."""
    # whatever stops the child (Ctrl-C, a broken pipe), the parent draws what did not arrive
    with contextlib.suppress(Exception, KeyboardInterrupt), conn:
        for name in names:
            conn.send((name, *_draw(analysis, name, dpi)))
        conn.send(None)


def _split(names: Sequence[str]) -> tuple[list[str], list[str]]:
    """Two shares of about equal cost, the costliest placed first (greedy)."""
    shares: tuple[list[str], list[str]] = ([], [])
    load = [0.0, 0.0]
    for name in sorted(names, key=lambda n: -COST.get(n, 1.0)):
        i = 0 if load[0] <= load[1] else 1
        shares[i].append(name)
        load[i] += COST.get(name, 1.0)
    return shares


def _workers(jobs: int | None) -> int:
    if jobs is not None:
        return check_int("jobs", jobs, minimum=1)
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cpus = os.cpu_count() or 1
    return min(2, cpus)


def render_figures(analysis: Any, names: Sequence[str], dpi: int,
                   step: Callable[[str], None], *, jobs: int | None = None
                   ) -> tuple[dict[str, bytes], dict[str, str]]:
    """PNG bytes of the figures `names` and the reasons of those that failed.

    Parameters
    ----------
    analysis : Analysis
    names : sequence of str
        Keys of :data:`relaytune.reports.figures.FIGURES`.
    dpi : int
    step : callable
        Called with ``'figure <name>'`` as each figure is done.
    jobs : int, optional
        Processes that draw (1: only this one); default 2 where the platform forks
        and two CPUs are available.

    Returns
    -------
    (dict, dict)
        ``{name: png}`` in the order of `names`, and ``{name: reason}``.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.reports import analyze_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=40.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",), rules=("simc",))
    >>> images, failed = render_figures(a, ("step", "nyquist"), 60, lambda s: None)
    >>> sorted(images), failed
    (['nyquist', 'step'], {})
    """
    results: dict[str, tuple[bytes | None, str | None]] = {}
    # a fork copies locks held by other Python threads: fork only a caller without threads,
    # tqdm's progress monitor aside (it only retunes the bar; the child never draws one)
    others = [t for t in threading.enumerate()
              if t is not threading.current_thread() and t.name != "tqdm_monitor"]
    forks = (sys.platform.startswith("linux") and not others
             and "fork" in multiprocessing.get_all_start_methods())
    if _workers(jobs) > 1 and len(names) > 1 and forks:
        _render_two(analysis, names, dpi, step, results)
    for name in names:  # serial, or what the child did not deliver
        if name not in results:
            results[name] = _draw(analysis, name, dpi)
            step(f"figure {name}")
    images = {n: png for n in names if (png := results[n][0]) is not None}
    failed = {n: err for n in names if (err := results[n][1]) is not None}
    return images, failed


def _render_two(analysis: Any, names: Sequence[str], dpi: int, step: Callable[[str], None],
                results: dict[str, tuple[bytes | None, str | None]]) -> None:
    """Draw one share here and the other in a forked child; fill `results` with both."""
    mine, theirs = _split(names)
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, analysis, theirs, dpi), daemon=True)
    try:
        with warnings.catch_warnings():
            # Python >= 3.12 warns about forking beside native threads (BLAS pools): the
            # child only draws, and a child that hangs is replaced by drawing here
            warnings.simplefilter("ignore", DeprecationWarning)
            proc.start()
    except OSError:  # no fork (memory, limits): draw everything here
        receive.close()
        send.close()
        return
    send.close()
    try:
        for name in mine:
            results[name] = _draw(analysis, name, dpi)
            step(f"figure {name}")
            _collect(receive, results, step, wait=0.0)
        while _collect(receive, results, step, wait=CHILD_TIMEOUT):
            pass
    finally:
        receive.close()
        if proc.is_alive():
            proc.kill()
        proc.join()


def _collect(receive: Any, results: dict[str, tuple[bytes | None, str | None]],
             step: Callable[[str], None], *, wait: float) -> bool:
    """Take what the child has sent, waiting up to `wait` s for the first; True while it works."""
    try:
        while True:
            if not receive.poll(wait):
                # nothing (more) yet: still working when not waiting, stuck when the wait ran out
                return wait == 0.0
            msg = receive.recv()
            if msg is None:
                return False
            name, png, err = msg
            results[name] = (png, err)
            step(f"figure {name}")
            wait = 0.0
    except (EOFError, OSError):  # the child ended without its final message
        return False
