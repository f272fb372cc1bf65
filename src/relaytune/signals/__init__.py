"""Analysis of measured traces (noisy): recordings, limit-cycle measurement."""

from relaytune.signals.limit_cycle import (
    FoldedWaveform,
    Harmonic,
    LimitCycle,
    measure_limit_cycle,
)
from relaytune.signals.quality import (
    ClippingReport,
    SamplingReport,
    check_sampling,
    detect_clipping,
    resample_uniform,
)
from relaytune.signals.recording import Recording, check_time

__all__ = [
    "ClippingReport",
    "FoldedWaveform",
    "Harmonic",
    "LimitCycle",
    "Recording",
    "SamplingReport",
    "check_sampling",
    "check_time",
    "detect_clipping",
    "measure_limit_cycle",
    "resample_uniform",
]
