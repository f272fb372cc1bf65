"""PID tuning: rules, forms, robustness, closed-loop validation and optimisation.

==================================  ====================================================
:func:`tune_pid`                    tune from a model (rule='auto' recommends one)
:func:`tune_all`                    every applicable rule on one model (reports)
:func:`tune_from_ultimate`          ZN / TL / Pessen / overshoot rules from (Ku, Pu)
:func:`ultimate_from_relay`         Ku = 4h/(pi sqrt(a^2 - eps^2)), Pu from a relay test
:func:`optimize_pid`                least load IAE subject to Ms <= ms_max
:func:`robustness`                  Ms, Mt, gain/phase/delay margins, stability (exact delay)
:func:`evaluate_closed_loop`        setpoint and load steps: IAE, ISE, overshoot, ...
:func:`recommend_rule`              the recommended rule for a model, with the reason
:func:`convert_gains`               parallel / ideal / series forms
:data:`RULES`                       every rule name with its source
==================================  ====================================================
"""

from relaytune.tuning.api import CONTROLLERS, RULES, tune_all, tune_from_ultimate, tune_pid
from relaytune.tuning.auto import AutoChoice, recommend_rule
from relaytune.tuning.closed_loop import ClosedLoopMetrics, ClosedLoopResponse, evaluate_closed_loop
from relaytune.tuning.forms import (
    FORMS,
    ControllerForms,
    IdealGains,
    ParallelGains,
    SeriesGains,
    convert_gains,
    ideal_to_parallel,
    ideal_to_series,
    parallel_to_ideal,
    series_to_ideal,
)
from relaytune.tuning.optimize import OptimizationResult, optimize_pid
from relaytune.tuning.result import Tuning
from relaytune.tuning.robustness import Margins, frequency_grid, robustness
from relaytune.tuning.rules_model import MODEL_RULES, ProcessModel, reduce_model
from relaytune.tuning.rules_ultimate import ULTIMATE_RULES, ultimate_from_relay

__all__ = [
    "CONTROLLERS",
    "FORMS",
    "MODEL_RULES",
    "RULES",
    "ULTIMATE_RULES",
    "AutoChoice",
    "ClosedLoopMetrics",
    "ClosedLoopResponse",
    "ControllerForms",
    "IdealGains",
    "Margins",
    "OptimizationResult",
    "ParallelGains",
    "ProcessModel",
    "SeriesGains",
    "Tuning",
    "convert_gains",
    "evaluate_closed_loop",
    "frequency_grid",
    "ideal_to_parallel",
    "ideal_to_series",
    "optimize_pid",
    "parallel_to_ideal",
    "recommend_rule",
    "reduce_model",
    "robustness",
    "series_to_ideal",
    "tune_all",
    "tune_from_ultimate",
    "tune_pid",
    "ultimate_from_relay",
]
