"""Reading and writing experiments, tables and models (atomic writes only)."""

from relaytune.io.atomic import atomic_path, atomic_write, atomic_write_bytes, atomic_write_text
from relaytune.io.files import read_experiment, sidecar_path, write_experiment

__all__ = [
    "atomic_path",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "read_experiment",
    "sidecar_path",
    "write_experiment",
]
