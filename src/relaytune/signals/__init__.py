"""Analysis of measured traces (noisy): recordings, limit-cycle measurement."""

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
    "Recording",
    "SamplingReport",
    "check_sampling",
    "check_time",
    "detect_clipping",
    "resample_uniform",
]
