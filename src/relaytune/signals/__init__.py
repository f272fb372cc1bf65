"""Analysis of measured traces (noisy): recordings, limit-cycle measurement."""

from relaytune.signals.recording import Recording, check_time

__all__ = ["Recording", "check_time"]
