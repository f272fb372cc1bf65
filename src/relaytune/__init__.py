"""relaytune: relay-feedback autotuning, from the experiment to the tuned PID."""

__version__ = "0.1.0"
