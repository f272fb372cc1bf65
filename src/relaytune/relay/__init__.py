"""Relay elements and relay-feedback experiments.

==================================  ==================================================
:class:`Relay`                      ideal, hysteresis or biased relay
:class:`PID`                        practical PID (online scheme, closed-loop tests)
:func:`simulate_relay_experiment`   one exact relay experiment -> RelayExperiment
:func:`simulate_relay_batch`        many experiments at once (equal to single runs)
:func:`simulate_limit_cycles`       many experiments, only their limit cycles kept (fast)
:func:`default_step`                default sample interval for a plant
:func:`default_duration`            default record length for a plant
:class:`ClosedLoopSimulator`        PID step tests of one plant, discretised once
==================================  ==================================================
"""

from relaytune.relay.batch import simulate_relay_batch
from relaytune.relay.elements import SWITCHING_MODES, Relay
from relaytune.relay.experiment import (
    ExperimentSettings,
    RelayExperiment,
    default_duration,
    default_step,
    simulate_relay_experiment,
)
from relaytune.relay.pid import PID
from relaytune.relay.step import ClosedLoopSimulator, StepTest
from relaytune.relay.summary import LimitCycleBatch, simulate_limit_cycles

__all__ = [
    "PID",
    "SWITCHING_MODES",
    "ClosedLoopSimulator",
    "ExperimentSettings",
    "LimitCycleBatch",
    "Relay",
    "RelayExperiment",
    "StepTest",
    "default_duration",
    "default_step",
    "simulate_limit_cycles",
    "simulate_relay_batch",
    "simulate_relay_experiment",
]
