"""Helpers shared by the sub-commands: JSON output, plant specs, seeds."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from relaytune.exceptions import InvalidParameterError

__all__ = ["emit_json", "jsonable", "nonnegative_float", "parse_floats", "parse_pair", "positive_float"]


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and non-finite floats to plain JSON values (NaN -> null).

    Examples
    --------
    >>> jsonable({"a": (1.0, float("nan")), "b": [float("inf")]})
    {'a': [1.0, None], 'b': [None]}
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    # a numpy value can only exist if numpy was imported: never import it here (start-up time)
    np = sys.modules.get("numpy")
    if np is None:
        return obj
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def emit_json(obj: Any) -> None:
    """Print one JSON object on stdout (sorted keys: the output is stable)."""
    json.dump(jsonable(obj), sys.stdout, indent=2, sort_keys=True, allow_nan=False)
    sys.stdout.write("\n")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def parse_floats(name: str, text: str, count: int) -> tuple[float, ...]:
    """Parse ``'a,b,c'`` into exactly `count` finite floats or raise InvalidParameterError."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InvalidParameterError(
            f"`{name}` must be {count} comma-separated numbers; got {text!r}."
        )
    return values


def parse_pair(name: str, text: str) -> tuple[float, float]:
    """Parse ``'a,b'`` into two finite floats (limits, calibrations, operating points)."""
    a, b = parse_floats(name, text, 2)
    return a, b
