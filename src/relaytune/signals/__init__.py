"""Analysis of measured traces (noisy): recordings, limit-cycle measurement."""

from relaytune.signals.limit_cycle import (
    FoldedWaveform,
    Harmonic,
    LimitCycle,
    measure_limit_cycle,
)
from relaytune.signals.recording import Recording, check_time

__all__ = [
    "FoldedWaveform",
    "Harmonic",
    "LimitCycle",
    "Recording",
    "check_time",
    "measure_limit_cycle",
]
