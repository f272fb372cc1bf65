"""Samples to disk as they arrive: a partial file that is readable at any moment.

:class:`ExperimentStream` writes ``run.partial.csv`` (columns ``t, u, y``) and its sidecar at
the start, appends each batch of samples with one ``write`` of whole lines (so even a killed
process leaves only complete rows, readable by :func:`relaytune.io.read_experiment`), and on
:meth:`~ExperimentStream.finish` writes the final sidecar and renames the data into place. A
previous file of the same name is replaced only then, so an interrupted run loses nothing
earlier.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from relaytune.exceptions import InvalidParameterError
from relaytune.io import atomic_write_text, sidecar_path, write_experiment
from relaytune.signals import Recording

__all__ = ["ExperimentStream", "partial_path"]

#: seconds between fsync calls (a power cut loses at most this much)
_FSYNC_EVERY = 2.0


def partial_path(out: str | os.PathLike[str]) -> Path:
    """Where a run to `out` streams until it ends: ``run.csv`` -> ``run.partial.csv``."""
    p = Path(out)
    return p.with_name(f"{p.stem}.partial.csv")


def _json(meta: dict[str, Any]) -> str:
    def default(obj: Any) -> Any:
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, (tuple, set, frozenset)):
            return sorted(obj) if isinstance(obj, (set, frozenset)) else list(obj)
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"cannot store {type(obj).__name__} in the sidecar")

    def finite(obj: Any) -> Any:  # JSON has no NaN: unknown values are null
        if isinstance(obj, float) and not np.isfinite(obj):
            return None
        if isinstance(obj, dict):
            return {k: finite(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [finite(v) for v in obj]
        return obj

    return json.dumps(finite(meta), indent=2, sort_keys=True, default=default) + "\n"


class ExperimentStream:
    """Append-only experiment file for a live acquisition.

    Parameters
    ----------
    out : path-like
        The final file, ``.csv`` or ``.parquet`` (samples stream to a partial CSV either way).
    metadata : dict
        Written to the partial file's sidecar at once (with ``"complete": false``).
    clock : callable
        Wall clock, for the periodic fsync.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> s = ExperimentStream(d / "run.csv", {"rig": "doc"})
    >>> s.append([0.0, 0.1], [1.0, 1.0], [0.0, 0.05])
    >>> (d / "run.partial.csv").read_text().splitlines()
    ['t,u,y', '0.0,1.0,0.0', '0.1,1.0,0.05']
    >>> paths = s.finish({"rig": "doc"})
    >>> sorted(p.name for p in d.iterdir())
    ['run.csv', 'run.csv.json']
    """

    def __init__(self, out: str | os.PathLike[str], metadata: dict[str, Any], *,
                 clock: Callable[[], float] | None = None) -> None:
        self.out = Path(out)
        suffix = self.out.suffix.lower()
        if suffix not in (".csv", ".parquet"):
            raise InvalidParameterError(f"`out` must end in .csv or .parquet; got {self.out.name!r}.")
        self.format = suffix.lstrip(".")
        self.partial = partial_path(self.out)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        import time

        self._clock = clock or time.monotonic
        self._fd = os.open(self.partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self.samples = 0
        self._synced = self._clock()
        os.write(self._fd, b"t,u,y\n")
        meta = dict(metadata)
        meta.update(complete=False, partial_of=self.out.name, columns=["t", "u", "y"], time_unit="s")
        atomic_write_text(sidecar_path(self.partial), _json(meta))

    def append(self, t: ArrayLike, u: ArrayLike, y: ArrayLike) -> None:
        """Write samples (whole lines in one system call)."""
        t, u, y = (np.asarray(a, dtype=np.float64) for a in (t, u, y))
        if t.size == 0:
            return
        # repr of a float reads back bit for bit
        text = "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), u.tolist(), y.tolist(),
                                                                 strict=True))
        data = text.encode("ascii")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self.samples += t.size
        now = self._clock()
        if now - self._synced > _FSYNC_EVERY:
            os.fsync(self._fd)
            self._synced = now

    def seal(self) -> int:
        """Close the partial file with whole lines only; returns the samples it holds.

        A Ctrl-C can land between a write and its count, or in the middle of a long
        write: the file, not the count, says what was recorded, and a torn last line is cut.
        """
        self._close()
        with open(self.partial, "rb+") as f:
            data = f.read()
            end = data.rfind(b"\n") + 1
            if end < len(data):
                f.truncate(end)
        self.samples = data.count(b"\n", 0, end) - 1
        return self.samples

    def finish(self, metadata: dict[str, Any]) -> tuple[Path, Path]:
        """Close, write the final sidecar and move the data into place; returns both paths."""
        self._close()
        meta = dict(metadata)
        meta.update(complete=True, columns=["t", "u", "y"], time_unit="s")
        side = sidecar_path(self.out)
        if self.format == "csv":
            os.replace(self.partial, self.out)
            atomic_write_text(side, _json(meta))
        else:
            import pandas as pd

            frame = pd.read_csv(self.partial)
            rec = Recording(t=frame["t"].to_numpy(), y=frame["y"].to_numpy(), u=frame["u"].to_numpy())
            write_experiment(rec, self.out, metadata=json.loads(_json(meta)))
            with contextlib.suppress(FileNotFoundError):
                self.partial.unlink()
        with contextlib.suppress(FileNotFoundError):
            sidecar_path(self.partial).unlink()
        return self.out, side

    def _close(self) -> None:
        if self._fd >= 0:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1

    def __del__(self) -> None:  # an abandoned stream still leaves a complete partial file
        with contextlib.suppress(Exception):
            if self._fd >= 0:
                os.close(self._fd)
