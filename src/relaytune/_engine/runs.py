"""The engine's Python face: parameter arrays, resumable runs, batches, discretisation.

`relaytune.plants` and `relaytune.relay` call these functions and never a compiled
kernel directly: this module owns the argument layout of the Python -> numba
boundary (`relaytune._engine.layout`) and chooses the compiled variant from the
plant's order (first-order plants compile only scalar code).

A :class:`Run` advances one experiment in calls of bounded work (about 50 ms), so
that the interpreter regains control between them: Ctrl-C is honoured within a
fraction of a second, and a caller can hand each window of samples to a writer
before computing the next (flat memory whatever the record length).

Examples
--------
>>> import numpy as np
>>> from relaytune._engine import runs
>>> A, B = np.array([[[-0.5]]]), np.array([[0.5]])
>>> Phi, G1, G2 = runs.zoh(A, B, np.array([0.5]), np.array([0.1]), np.array([0.0]))
>>> round(float(Phi[0, 0, 0]), 12)                   # e^{-0.1/2}
0.951229424501
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._engine import layout as L
from relaytune._engine.events import queue_capacity
from relaytune._engine.lanes import LANES, lane_groups
from relaytune._engine.loop import init_loop_state, loop_chunk
from relaytune._engine.propagate import work_rows, zoh1_batch, zoh_batch
from relaytune._engine.relay_loop import init_relay_state, relay_chunk

__all__ = ["Run", "as_mats", "batch_size", "in_threads", "loop_params", "run_batch", "zoh",
           "zoh_call"]

Mats = tuple[NDArray[np.float64], ...]

#: a single run's kernel calls are bounded by samples and work, not by passes
_NO_PASS_LIMIT = 1 << 62



def zoh(A: NDArray[np.float64], B: NDArray[np.float64], norm_a: NDArray[np.float64],
        dts: NDArray[np.float64], f: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Exact ZOH matrices ``(Phi, G1, G2)`` of a stack of plants (leading axis), dead time split.

    `A` is (N, n, n), `B` (N, n); `norm_a`, `dts` (s) and `f` (the fractional dead time in
    samples) have one entry per plant. See `relaytune.plants._discretize` for the formulas.
    """
    N, n = A.shape[0], A.shape[1]
    Phi = np.empty((N, n, n))
    G1 = np.empty((N, n))
    G2 = np.empty((N, n))
    fn, args = zoh_call(A, B, norm_a, dts, f, Phi, G1, G2)
    fn(*args)
    return Phi, G1, G2


def zoh_call(A: NDArray[np.float64], B: NDArray[np.float64], norm_a: NDArray[np.float64],
             dts: NDArray[np.float64], f: NDArray[np.float64], Phi: NDArray[np.float64],
             G1: NDArray[np.float64], G2: NDArray[np.float64]) -> tuple[Any, tuple[Any, ...]]:
    """The kernel and arguments that fill `Phi`, `G1`, `G2` for :func:`zoh`."""
    N, n = A.shape[0], A.shape[1]
    dts = np.ascontiguousarray(dts, dtype=np.float64)
    f = np.ascontiguousarray(f, dtype=np.float64)
    if n == 1:
        # first-order plants: the closed form alone (the matrix propagators are not compiled)
        return zoh1_batch, (np.ascontiguousarray(A[:, 0, 0]), np.ascontiguousarray(B[:, 0]), dts,
                            f, Phi.reshape(N), G1.reshape(N), G2.reshape(N))
    return zoh_batch, (np.ascontiguousarray(A), np.ascontiguousarray(B),
                       np.ascontiguousarray(norm_a, dtype=np.float64), dts, f, Phi, G1, G2)


def loop_params(
    *, m: Any, f: Any, dt: Any, norm_a: Any, n_steps: int, dff: Any = 0.0, relay_on: Any = False,
    exact: Any = False, high: Any = 0.0, low: Any = 0.0, eps: Any = 0.0, init_high: Any = True,
    pid_on: Any = False, kp: Any = 0.0, ki: Any = 0.0, kd: Any = 0.0, tf: Any = 0.0,
    bw: Any = 1.0, cw: Any = 0.0, tt: Any = 0.0, umin: Any = -np.inf, umax: Any = np.inf,
    u0: Any = 0.0, y0: Any = 0.0, r0: Any = 0.0, r_step_k: Any = None, r_step: Any = 0.0,
    quant: Any = 0.0, count: int | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The ``(ipar, fpar)`` arrays of one experiment, or of `count` (rows; arguments may then
    be arrays with one entry per experiment).

    `high`, `low`, `eps` are the relay's two outputs and hysteresis, `kp ... tt` the PID's
    gains, derivative filter, setpoint and derivative weights and tracking time. A
    whole-sample dead time `m` beyond the record is clipped to ``n_steps + 1``: no input
    reaches the plant in the record either way, and the delay line stays as short as the
    record.
    """
    shape = () if count is None else (count,)
    ipar = np.zeros((*shape, L.N_IPAR), dtype=np.int64)
    fpar = np.zeros((*shape, L.N_FPAR))
    ipar[..., L.M] = np.minimum(m, n_steps + 1)
    ipar[..., L.N_STEPS] = n_steps
    ipar[..., L.EXACT] = exact
    ipar[..., L.INIT_HIGH] = init_high
    ipar[..., L.RELAY_ON] = relay_on
    ipar[..., L.PID_ON] = pid_on
    ipar[..., L.R_STEP_K] = n_steps + 1 if r_step_k is None else r_step_k
    for slot, value in ((L.F, f), (L.DT, dt), (L.NORM_A, norm_a), (L.DFF, dff),
                        (L.HIGH_OUT, high), (L.LOW_OUT, low), (L.EPS, eps), (L.UMIN, umin),
                        (L.UMAX, umax), (L.U0, u0), (L.Y0, y0), (L.R0, r0), (L.QUANT, quant),
                        (L.KP, kp), (L.KI, ki), (L.KD, kd), (L.TF, tf), (L.BW, bw), (L.CW, cw),
                        (L.TT, tt), (L.R_STEP, r_step)):
        fpar[..., slot] = value
    return ipar, fpar


def steps_per_call(n: int) -> int:
    """Samples advanced per kernel call for an n-state plant: about 50 ms of regular steps."""
    return max(1 << 12, (1 << 25) // (n * n + 4))


def batch_size(n: int, n_steps: int) -> int:
    """Experiments of `n` states and `n_steps` samples per batch call: about 0.25 s of work."""
    return max(4 * LANES, (1 << 28) // ((n * n + 4) * max(n_steps, 1)))


def work_per_call(n: int) -> int:
    """Event-step work per kernel call (pieces of input propagated; a stiff piece costs about
    ``(n + 1)^3`` multiply-adds a squaring): about 0.25 s at worst."""
    return min(1 << 16, max(64, (1 << 21) // (n + 1) ** 3))


class Run:
    """One experiment, advanced chunk by chunk: the relay-only loop or the general loop.

    Parameters
    ----------
    mats : tuple of ndarray
        ``(A, B, C, Phi, G1, G2)`` of the plant (C-contiguous float64).
    ipar, fpar : ndarray
        From :func:`loop_params`.
    general : bool
        The general loop (PID, external input, feed-through) instead of the relay-only loop.
    max_switches : int
        Switching instants stored.
    ext : tuple of ndarray, optional
        ``(ext_u, ext_t, ext_d)`` of the general loop (default: none).
    sw : tuple of ndarray, optional
        ``(switch_times, ext_hi, ext_lo)`` buffers of the relay loop (default: `max_switches`
        instants and no extremes).
    state : (ndarray, ndarray), optional
        ``(ist, fst)`` arrays (zeros) to keep the loop state in (default: new ones).
    """

    __slots__ = (
        "_ext",
        "_fn",
        "fpar",
        "fst",
        "general",
        "ipar",
        "ist",
        "mats",
        "n",
        "scratch",
        "started",
        "sw",
        "work",
    )

    def __init__(self, mats: Mats, ipar: NDArray[np.int64], fpar: NDArray[np.float64], *,
                 general: bool, max_switches: int,
                 ext: tuple[NDArray[np.float64], ...] | None = None,
                 sw: tuple[NDArray[np.float64], ...] | None = None,
                 state: tuple[NDArray[np.int64], NDArray[np.float64]] | None = None) -> None:
        self.mats = mats
        self.ipar = ipar
        self.fpar = fpar
        self.general = general
        self.n = n = mats[0].shape[0]
        m = int(ipar[L.M])
        if general:
            size = m + 2
        else:
            # power-of-two ring: slot of v_j is j & mask; for j < 0 a slot not yet written
            size = 1
            while size < m + 2:
                size *= 2
        qcap = int(queue_capacity.py_func(m))  # its Python source: nothing to compile
        self.scratch = (np.zeros(n), np.zeros(n), np.zeros(size), np.empty(qcap), np.empty(qcap),
                        np.empty(L.MAX_STEP_EVENTS), np.empty(L.MAX_STEP_EVENTS))
        self.work = None if n == 1 else np.empty((work_rows.py_func(n), n + 1))
        if state is None:
            self.ist = np.zeros(L.N_IST, dtype=np.int64)
            self.fst = np.zeros(L.N_FST)
        else:  # rows of a batch's state arrays (zeros), which receive the outcome
            self.ist, self.fst = state
        empty = np.zeros(0)
        self.sw = sw if sw is not None else (np.empty(max_switches), empty, empty)
        self._ext = ext if ext is not None else (empty, empty, empty)
        self.started = False

    @property
    def k(self) -> int:
        """The next sample to compute."""
        return int(self.ist[L.K]) + (1 if self.finished else 0)

    @property
    def finished(self) -> bool:
        """The run is over (its last sample done, or a stop: see `status`)."""
        return bool(self.ist[L.FIN])

    @property
    def status(self) -> int:
        """`relaytune._engine.layout` status code (OK, DIVERGED, CHATTER_CAP, UNRESOLVED)."""
        return int(self.ist[L.STATUS])

    @property
    def n_switches(self) -> int:
        """Relay switches so far (stored or not)."""
        return int(self.ist[L.N_SW])

    @property
    def high(self) -> bool:
        """The relay state after the last sample computed."""
        return bool(self.ist[L.HIGH])

    def switch_times(self) -> NDArray[np.float64]:
        """A copy of the stored switching instants (s)."""
        return self.sw[0][: min(self.n_switches, self.sw[0].shape[0])].copy()

    def advance(self, k_stop: int, *, noise: NDArray[np.float64],
                sig: tuple[NDArray[np.float64], ...] | None, base: int = 0) -> None:
        """Compute samples up to `k_stop` (exclusive), or until the run ends.

        `noise` and `sig` are windows starting at sample `base`: `sig` ``(y, y_true, u)``
        must cover ``[base, k_stop)`` and a non-empty `noise` ``[base, k_stop]`` (the loop
        reads one sample ahead). `sig` None stores no signals (relay loop only). Returns
        between kernel calls of bounded work, so a KeyboardInterrupt stops it within a
        fraction of a second.
        """
        self.ist[L.WBASE] = base
        if not self.started:
            fn, args = self.init_call(noise)
            fn(*args)
            self.started = True
        per_call = steps_per_call(self.n)
        while not self.finished and self.ist[L.K] < k_stop:
            fn, args = self.chunk_call(min(k_stop, int(self.ist[L.K]) + per_call), noise, sig)
            fn(*args)

    def init_call(self, noise: NDArray[np.float64]) -> tuple[Any, tuple[Any, ...]]:
        """The kernel and arguments that set up the state before the first sample."""
        if self.general:
            return init_loop_state, (self.ipar, self.fpar, self.ist, self.fst)
        return init_relay_state, (self.ipar, self.fpar, self.ist, self.fst, noise)

    def chunk_call(self, k_call: int, noise: NDArray[np.float64],
                   sig: tuple[NDArray[np.float64], ...] | None) -> tuple[Any, tuple[Any, ...]]:
        """The kernel and arguments of one call of bounded work, up to sample `k_call`."""
        budget = work_per_call(self.n)
        if self.general:
            return loop_chunk, (self.mats, self.ipar, self.fpar, self.ist, self.fst, self.scratch,
                                self.work, noise, self._ext, sig, self.sw[0], k_call, budget)
        return relay_chunk, (self.mats, self.ipar, self.fpar, self.ist, self.fst, self.scratch,
                             self.work, noise, sig, self.sw, k_call, budget,
                             int(self.ipar[L.N_STEPS]), _NO_PASS_LIMIT)


def run_batch(mats: Mats, ipar: NDArray[np.int64], fpar: NDArray[np.float64], *,
              noise: NDArray[np.float64], sig: tuple[NDArray[np.float64], ...] | None,
              sw: tuple[NDArray[np.float64], ...],
              threads: int | None = None) -> NDArray[np.int64]:
    """Run a stack of relay-only experiments to their ends; return their final ``ist`` rows.

    `mats` ``(A, B, C, Phi, G1, G2)`` stacked (leading axis: experiment); `ipar`, `fpar`
    one row per experiment (one record length for all); `noise` (N, n_steps) or (N, 0);
    `sig` ``(y, y_true, u)`` (N, n_steps) each, or None to store no signals; `sw`
    ``(switch_times, ext_hi, ext_lo)`` one row per experiment (`ext_hi`, `ext_lo` of width 0
    to keep no extremes). Outcome per row: ``ist[:, STATUS]``, ``ist[:, N_SW]``,
    ``ist[:, HIGH]``.

    Every experiment is computed exactly as its single run: first-order, noise-free,
    signal-free analog-relay batches by the lane pool (`relaytune._engine.lanes`), every
    other one experiment by experiment with the single run's kernel. The kernels release
    the GIL and run in `threads` threads (default: ``NUMBA_NUM_THREADS``, the cores).
    """
    N = ipar.shape[0]
    ist = np.zeros((N, L.N_IST), dtype=np.int64)
    fst = np.zeros((N, L.N_FST))
    pooled = (mats[0].shape[1] == 1 and sig is None and noise.shape[1] == 0
              and bool(np.all(ipar[:, L.EXACT] != 0)) and bool(np.all(fpar[:, L.QUANT] == 0.0)))
    if pooled:
        groups = (N + LANES - 1) // LANES

        def lanes(g0: int, g1: int) -> None:
            lane_groups(mats, ipar, fpar, ist, fst, sw, g0, g1)

        in_threads(lanes, groups, threads=threads)
        return ist

    def singles(j0: int, j1: int) -> None:
        for j in range(j0, j1):
            run = Run(tuple(a[j] for a in mats), ipar[j], fpar[j], general=False, max_switches=0,
                      sw=(sw[0][j], sw[1][j], sw[2][j]), state=(ist[j], fst[j]))
            run.advance(int(ipar[j, L.N_STEPS]), noise=noise[j],
                        sig=None if sig is None else (sig[0][j], sig[1][j], sig[2][j]))

    in_threads(singles, N, threads=threads)
    return ist


def in_threads(task: Callable[[int, int], None], count: int, *,
               threads: int | None = None) -> None:
    """``task(i0, i1)`` over ``range(count)`` cut into pieces, in a pool of threads.

    The tasks call kernels that release the GIL. A KeyboardInterrupt (or an error) in any
    piece stops the pieces not yet started and is raised once the running ones return
    (each is a few kernel calls of bounded work).
    """
    import numba

    if threads is None:
        threads = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]  # set at import
    threads = max(1, min(threads, count))
    if threads == 1:
        task(0, count)
        return
    size = max(1, -(-count // (8 * threads)))  # eight pieces a thread: balanced, stoppable
    stop = threading.Event()

    def piece(i0: int) -> None:
        if not stop.is_set():
            task(i0, min(count, i0 + size))

    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="relaytune") as pool:
        futures = [pool.submit(piece, i0) for i0 in range(0, count, size)]
        try:
            for fut in futures:
                fut.result()
        except BaseException:
            stop.set()
            for fut in futures:
                fut.cancel()
            raise


def as_mats(arrays: Sequence[Any]) -> Mats:
    """``(A, B, C, Phi, G1, G2)`` as C-contiguous float64 arrays (the kernels' types)."""
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
