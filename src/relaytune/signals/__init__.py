"""Analysis of measured traces (noisy): recordings, limit-cycle measurement."""

from relaytune.signals.info import SWITCHING, ExperimentInfo, RelaySettings, normalize_switching
from relaytune.signals.limit_cycle import (
    FoldedWaveform,
    Harmonic,
    LimitCycle,
    RelaySwitches,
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
    "SWITCHING",
    "ClippingReport",
    "ExperimentInfo",
    "FoldedWaveform",
    "Harmonic",
    "LimitCycle",
    "Recording",
    "RelaySettings",
    "RelaySwitches",
    "SamplingReport",
    "check_sampling",
    "check_time",
    "detect_clipping",
    "measure_limit_cycle",
    "normalize_switching",
    "resample_uniform",
]
