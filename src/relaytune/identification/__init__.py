"""identification layer: models from relay limit cycles.

====================================  ==================================================
:func:`identify`                      one call: Recording/LimitCycle -> Identification
:func:`identify_from_values`          from (amplitude, period, relay height) alone
:func:`measure_experiment`            measure once, identify many times
:func:`compare_models`                every structure and method; the one to use, and why
:data:`STRUCTURES`                    model structures (:mod:`.structures`)
:func:`method_names`, `get_method`    identification methods (:mod:`.methods`)
:mod:`.describing`                    describing-function formulas (reference eqs.)
:mod:`.exact`                         exact limit-cycle relations (closed forms)
:mod:`.relations`                     what they return: `LagDelay`, `GainDelay`, `GainLagDelay`
:mod:`.forward`                       exact forward model ``predict_limit_cycle``
:mod:`.harmonic`                      fit to measured harmonics ``G(j k w)``
:mod:`.fit`                           least-squares fit of the whole waveform
:mod:`.online`                        online scheme (relay in parallel with a PID)
:mod:`.ultimate`                      ultimate gain/period, model vs. classic 4h/(pi a)
====================================  ==================================================
"""

from relaytune.identification.api import METHODS, identify, identify_from_values
from relaytune.identification.describing import (
    THESIS_PI,
    describing_function,
    df_fopdt,
    df_ifopdt,
    df_ipdt,
    df_sopdt,
    df_thesis_sopdt,
    df_ufopdt,
)
from relaytune.identification.exact import (
    exact_fopdt,
    exact_fopdt_asymmetric,
    exact_fopdt_unknown_gain,
    exact_ifopdt,
    exact_ipdt,
    exact_sopdt,
    exact_ufopdt,
)
from relaytune.identification.experiment import MeasuredExperiment, measure_experiment
from relaytune.identification.forward import PredictedLimitCycle, predict_limit_cycle
from relaytune.identification.methods import Method, get_method, method_names
from relaytune.identification.problem import Estimate, Problem
from relaytune.identification.relations import GainDelay, GainLagDelay, LagDelay
from relaytune.identification.result import Identification
from relaytune.identification.selection import (
    DEFAULT_STRUCTURES,
    ModelComparison,
    compare_models,
    waveform_misfit,
)
from relaytune.identification.structures import STRUCTURES, Structure, get_structure, structure_of
from relaytune.identification.ultimate import UltimatePoint, ultimate_point

__all__ = [
    "DEFAULT_STRUCTURES",
    "METHODS",
    "STRUCTURES",
    "THESIS_PI",
    "Estimate",
    "GainDelay",
    "GainLagDelay",
    "Identification",
    "LagDelay",
    "MeasuredExperiment",
    "Method",
    "ModelComparison",
    "PredictedLimitCycle",
    "Problem",
    "Structure",
    "UltimatePoint",
    "compare_models",
    "describing_function",
    "df_fopdt",
    "df_ifopdt",
    "df_ipdt",
    "df_sopdt",
    "df_thesis_sopdt",
    "df_ufopdt",
    "exact_fopdt",
    "exact_fopdt_asymmetric",
    "exact_fopdt_unknown_gain",
    "exact_ifopdt",
    "exact_ipdt",
    "exact_sopdt",
    "exact_ufopdt",
    "get_method",
    "get_structure",
    "identify",
    "identify_from_values",
    "measure_experiment",
    "method_names",
    "predict_limit_cycle",
    "structure_of",
    "ultimate_point",
    "waveform_misfit",
]
