"""PID tuning: rules, forms, robustness, closed-loop validation and optimisation.

==================================  ====================================================
:func:`tune_pid`                    tune from a model for the loop as it runs (rule='auto')
:class:`LoopConditions`             sample time, output limits, setpoint weight, noise, goal
:data:`GOALS`                       'load', 'setpoint', 'no-overshoot': what 'auto' optimises
:func:`tune_all`                    every applicable rule on one model (reports)
:func:`tune_from_ultimate`          ZN / TL / Pessen / overshoot rules from (Ku, Pu)
:func:`ultimate_from_relay`         Ku = 4h/(pi sqrt(a^2 - eps^2)), Pu from a relay test
                                    (defined in :mod:`relaytune.relay`)
:func:`optimize_pid`                least load IAE subject to Ms <= ms_max
:func:`robustness`                  Ms, Mt, gain/phase/delay margins, stability (exact delay;
                                    of the sampled loop with ``sample_time``)
:func:`evaluate_ms`                 Ms of one PID on each of several plausible models
:func:`u_noise_std`                 std of u caused by measurement noise (sampled loop, exact)
:func:`sampled_frequency_response`  the plant as a digital controller sees it (ZOH, exact)
:data:`BENCHMARK_BATCH`             the Åström–Hägglund benchmark plants as specs
:func:`evaluate_closed_loop`        setpoint and load steps: IAE, ISE, overshoot, ...
:func:`recommend_rule`              the recommended rule for a model, with the reason
:func:`convert_gains`               parallel / ideal / series forms
:data:`RULES`                       every rule name with its source
==================================  ====================================================
"""

from relaytune.relay import ultimate_from_relay
from relaytune.tuning.api import CONTROLLERS, RULES, tune_all, tune_from_ultimate, tune_pid
from relaytune.tuning.auto import AutoChoice, recommend_rule
from relaytune.tuning.benchmark_batch import BENCHMARK_BATCH
from relaytune.tuning.closed_loop import ClosedLoopMetrics, ClosedLoopResponse, evaluate_closed_loop
from relaytune.tuning.conditions import GOALS, LoopConditions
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
from relaytune.tuning.result import SCHEMA_VERSION, Tuning
from relaytune.tuning.robustness import Margins, evaluate_ms, frequency_grid, robustness
from relaytune.tuning.rules_model import MODEL_RULES, ProcessModel, reduce_model
from relaytune.tuning.rules_ultimate import ULTIMATE_RULES
from relaytune.tuning.sampled import sampled_frequency_response, u_noise_std

__all__ = [
    "BENCHMARK_BATCH",
    "CONTROLLERS",
    "FORMS",
    "GOALS",
    "MODEL_RULES",
    "RULES",
    "SCHEMA_VERSION",
    "ULTIMATE_RULES",
    "AutoChoice",
    "ClosedLoopMetrics",
    "ClosedLoopResponse",
    "ControllerForms",
    "IdealGains",
    "LoopConditions",
    "Margins",
    "OptimizationResult",
    "ParallelGains",
    "ProcessModel",
    "SeriesGains",
    "Tuning",
    "convert_gains",
    "evaluate_closed_loop",
    "evaluate_ms",
    "frequency_grid",
    "ideal_to_parallel",
    "ideal_to_series",
    "optimize_pid",
    "parallel_to_ideal",
    "recommend_rule",
    "reduce_model",
    "robustness",
    "sampled_frequency_response",
    "series_to_ideal",
    "tune_all",
    "tune_from_ultimate",
    "tune_pid",
    "u_noise_std",
    "ultimate_from_relay",
]
