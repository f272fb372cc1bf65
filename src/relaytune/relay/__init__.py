"""Relay elements and relay-feedback experiments.

==================================  ==================================================
:class:`Relay`                      ideal, hysteresis or biased relay
:class:`PID`                        practical PID (online scheme, closed-loop tests)
:func:`simulate_relay_experiment`   one exact relay experiment -> RelayExperiment
:func:`simulate_relay_batch`        many experiments at once (equal to single runs)
:func:`simulate_limit_cycles`       many experiments, only their limit cycles kept (fast)
:func:`stream_relay_experiment`     one experiment window by window (flat memory)
:func:`default_step`                default sample interval for a plant
:func:`default_duration`            default record length for a plant
:class:`ClosedLoopSimulator`        PID step tests of one plant, discretised once
:func:`kernel_status`               which compiled kernels a call needs are not cached yet
:func:`compile_kernels`             compile the simulation kernels ahead
:func:`ultimate_from_relay`         the classic estimate of Ku and Pu from a relay test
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
from relaytune.relay.kernels import (
    KERNEL_SECONDS,
    KERNELS,
    CompiledKernels,
    KernelStatus,
    compile_kernels,
    kernel_status,
    simulation_kernels,
)
from relaytune.relay.pid import PID
from relaytune.relay.step import ClosedLoopSimulator, StepTest
from relaytune.relay.stream import ExperimentChunk, ExperimentStream, stream_relay_experiment
from relaytune.relay.summary import LimitCycleBatch, simulate_limit_cycles
from relaytune.relay.ultimate import RelayUltimate, ultimate_from_relay

__all__ = [
    "KERNELS",
    "KERNEL_SECONDS",
    "PID",
    "SWITCHING_MODES",
    "ClosedLoopSimulator",
    "CompiledKernels",
    "ExperimentChunk",
    "ExperimentSettings",
    "ExperimentStream",
    "KernelStatus",
    "LimitCycleBatch",
    "Relay",
    "RelayExperiment",
    "RelayUltimate",
    "StepTest",
    "compile_kernels",
    "default_duration",
    "default_step",
    "kernel_status",
    "simulate_limit_cycles",
    "simulate_relay_batch",
    "simulate_relay_experiment",
    "simulation_kernels",
    "stream_relay_experiment",
    "ultimate_from_relay",
]
