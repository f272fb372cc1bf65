"""Reading and writing experiments, tables and models (atomic writes only)."""

from relaytune.io.atomic import (
    atomic_directory,
    atomic_path,
    atomic_paths,
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
    check_output,
)
from relaytune.io.files import read_experiment, write_experiment
from relaytune.io.scope import detect_scope_style, read_scope
from relaytune.io.sidecar import ExperimentFiles, sidecar_path
from relaytune.io.stream import ExperimentWriter, open_experiment_writer
from relaytune.io.tables import load_thesis_table, read_reference_table, write_reference_table

__all__ = [
    "ExperimentFiles",
    "ExperimentWriter",
    "atomic_directory",
    "atomic_path",
    "atomic_paths",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output",
    "detect_scope_style",
    "load_thesis_table",
    "open_experiment_writer",
    "read_experiment",
    "read_reference_table",
    "read_scope",
    "sidecar_path",
    "write_experiment",
    "write_reference_table",
]
