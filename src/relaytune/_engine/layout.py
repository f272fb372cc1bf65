"""Slots of the arrays that carry an experiment across the Python -> numba boundary.

A kernel call takes a handful of grouped arguments instead of forty scalars:

* ``ipar`` (int64) and ``fpar`` (float64): the experiment's constants (relay, PID,
  operating point, discretisation scalars), set once by :mod:`relaytune._engine.runs`;
* ``ist`` (int64) and ``fst`` (float64): the loop state, read at the start of a call
  and written back at its end, so a run can be advanced chunk by chunk and resumed
  exactly where it stopped (the same floating-point operations as one long call).

The kernels read these slots into local variables once per call or per relay event,
never per sample, so the grouping costs nothing in the hot loops (measured in
``docs/benchmarks.md`` ``## simulate``).

Examples
--------
>>> from relaytune._engine import layout
>>> layout.N_IPAR > layout.N_STEPS and layout.N_FPAR > layout.DT
True
"""

from __future__ import annotations

# ---- kernel status codes (ist[STATUS]) ------------------------------------------------
#: the run reached its last sample
OK = 0
#: the output or the state left +-1e12 (an unstable loop); later samples are NaN
DIVERGED = 1
#: more than MAX_SWITCH_PER_STEP relay switches inside one sample (the run goes on)
CHATTER_CAP = 2
#: the run used more than its work budget of exact event evaluations (the relay switched
#: far more often than the samples can show: a plant far faster than `dt`); it stopped
UNRESOLVED = 3

MAX_SWITCH_PER_STEP = 16
MAX_STEP_EVENTS = 64
#: largest event queue (relay edges in flight within one dead time)
MAX_QUEUE = 1 << 16
#: work budget of a run, in pieces of piecewise-constant input propagated exactly by the
#: event steps: so many per sample, plus a fixed allowance (a legitimate record needs a
#: few per sample at most; one that needs more switches faster than its samples show)
WORK_PER_STEP = 64
WORK_FREE = 16384
#: the most work one event step may take before the run stops
MAX_STEP_WORK = 2048

# ---- ipar: integer constants of one experiment ---------------------------------------
(M, N_STEPS, EXACT, INIT_HIGH, RELAY_ON, PID_ON, R_STEP_K) = range(7)
N_IPAR = 7

# ---- fpar: float constants of one experiment -----------------------------------------
(F, DT, NORM_A, DFF, HIGH_OUT, LOW_OUT, EPS, UMIN, UMAX, U0, Y0, R0, QUANT,
 KP, KI, KD, TF, BW, CW, TT, R_STEP) = range(21)
N_FPAR = 21

# ---- ist: integer loop state ----------------------------------------------------------
# Q_HEAD..EXT_I are also the event step's (relaytune._engine.events.event_step)
(Q_HEAD, Q_LEN, N_SW, STATUS, HIGH, EXT_I,
 K, PREV, K_EV, FIN, WORK, WBASE, PW, PB, PA,
 ALONE, NEED, CH_HEAD, CH_LEN, CH_LAST, SLOT) = range(21)
N_IST = 21

# ---- fst: float loop state ------------------------------------------------------------
(LEVEL, YT_NEXT, X0, NK1, RUN_HI, RUN_LO, I_TERM, D_TERM, Y_PREV, R_PREV) = range(10)
N_FST = 10
