"""Experiment files written window by window (flat memory), atomically with their sidecar.

:func:`open_experiment_writer` returns an :class:`ExperimentWriter` that appends
windows of samples to a temporary file beside the target: CSV through Arrow's
CSV writer (shortest round-trip float text, so the file reads back bit for bit),
Parquet through :class:`pyarrow.parquet.ParquetWriter` (one row group a window).
:meth:`ExperimentWriter.commit` writes the JSON sidecar and renames both files
into place, sidecar first, with SIGINT and SIGTERM held back between the two
renames; leaving the ``with`` block any other way (an error, Ctrl-C, SIGTERM
turned into an exception) removes the temporary file and leaves any earlier
file of that name untouched.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from relaytune.exceptions import InvalidParameterError
from relaytune.io.files import COLUMNS, _format_of, _json_default, sidecar_path
from relaytune.io.sidecar import ExperimentFiles

__all__ = ["ExperimentWriter", "open_experiment_writer"]


class ExperimentWriter:
    """Appends windows of an experiment to a temporary file; :meth:`commit` puts it in place.

    Use it as a context manager (see :func:`open_experiment_writer`).

    Attributes
    ----------
    path : Path
        The target data file (``.csv`` or ``.parquet``).
    columns : tuple of str
        Column names, in file order.
    rows : int
        Rows written so far.
    """

    def __init__(self, path: str | os.PathLike[str], columns: Sequence[str] = COLUMNS) -> None:
        self.path = Path(path)
        self.format = _format_of(self.path)
        self.columns = tuple(columns)
        if not self.columns or len(set(self.columns)) != len(self.columns):
            raise InvalidParameterError(f"`columns` must be distinct names; got {columns!r}.")
        self.rows = 0
        self._tmp: Path | None = None
        self._fh: Any = None
        self._writer: Any = None
        self._committed = False

    def __enter__(self) -> Self:
        self._open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._committed:
            self.abort()

    def _open(self) -> None:
        import pyarrow as pa

        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                    dir=self.path.parent)
        self._tmp = Path(name)
        self._fh = os.fdopen(fd, "wb")
        schema = pa.schema([(c, pa.float64()) for c in self.columns])
        if self.format == "csv":
            import pyarrow.csv as pacsv

            self._fh.write((",".join(self.columns) + "\n").encode())
            self._writer = pacsv.CSVWriter(self._fh, schema, write_options=pacsv.WriteOptions(
                include_header=False, quoting_style="none"))
        else:
            import pyarrow.parquet as pq

            self._writer = pq.ParquetWriter(self._fh, schema)

    def write(self, columns: Mapping[str, ArrayLike]) -> None:
        """Append one window: every column, of one length, as float64."""
        import pyarrow as pa

        if self._writer is None:
            raise InvalidParameterError("the writer is not open: use it in a `with` block "
                                        "(`with open_experiment_writer(path) as w:`).")
        missing = [c for c in self.columns if c not in columns]
        if missing:
            raise InvalidParameterError(f"the window lacks column(s) {', '.join(missing)}.")
        arrays = [np.ascontiguousarray(columns[c], dtype=np.float64) for c in self.columns]
        n = arrays[0].shape[0]
        if any(a.ndim != 1 or a.shape[0] != n for a in arrays):
            raise InvalidParameterError("every column of a window must be 1-d and of one length.")
        self._writer.write(pa.record_batch(arrays, names=list(self.columns)))
        self.rows += n

    def commit(self, metadata: Mapping[str, Any]) -> ExperimentFiles:
        """Finish the data file, write the sidecar, and rename both into place.

        `metadata` goes to the sidecar, with ``columns`` and ``time_unit`` (``'s'``) added
        when absent. Returns the :class:`~relaytune.io.sidecar.ExperimentFiles` written.
        """
        if self._writer is None or self._tmp is None:
            raise InvalidParameterError("the writer is not open (or already committed): use it "
                                        "in a `with` block and commit once.")
        self._writer.close()
        self._writer = None
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        meta = dict(metadata)
        meta.setdefault("columns", list(self.columns))
        meta.setdefault("time_unit", "s")
        side = sidecar_path(self.path)
        fd, side_tmp_name = tempfile.mkstemp(prefix=f".{side.name}.", suffix=".tmp",
                                             dir=side.parent)
        side_tmp = Path(side_tmp_name)
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(json.dumps(meta, indent=2, sort_keys=True, default=_json_default) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            umask = os.umask(0)
            os.umask(umask)
            for tmp in (side_tmp, self._tmp):
                tmp.chmod(0o666 & ~umask)  # mkstemp makes 0600; give what open() would
            with _signals_held():
                os.replace(side_tmp, side)
                os.replace(self._tmp, self.path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                side_tmp.unlink()
            raise
        self._committed = True
        self._tmp = None
        return ExperimentFiles(self.path, side)

    def abort(self) -> None:
        """Close and delete the temporary file (the target is left as it was)."""
        with contextlib.suppress(Exception):
            if self._writer is not None:
                self._writer.close()
        self._writer = None
        with contextlib.suppress(Exception):
            if self._fh is not None:
                self._fh.close()
        if self._tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                self._tmp.unlink()
            self._tmp = None


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the block (delivered after it): the two renames of a
    commit happen both or neither, whatever the user presses."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):  # a platform without signal masks
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def open_experiment_writer(path: str | os.PathLike[str], *,
                           columns: Sequence[str] = COLUMNS) -> ExperimentWriter:
    """Open an experiment file for writing window by window (CSV or Parquet, by suffix).

    Parameters
    ----------
    path : path-like
        The data file, ``.csv`` or ``.parquet``; its sidecar is
        :func:`~relaytune.io.sidecar_path` of it.
    columns : sequence of str
        Column names, in file order (default ``t, u, y, y_true, r``).

    Returns
    -------
    ExperimentWriter
        A context manager: nothing appears at `path` until :meth:`~ExperimentWriter.commit`.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from relaytune.io import open_experiment_writer, read_experiment
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> with open_experiment_writer(path, columns=("t", "u", "y")) as w:
    ...     for k0 in (0, 30):
    ...         t = np.arange(k0, k0 + 30) * 0.1
    ...         w.write({"t": t, "u": np.sign(np.sin(t)), "y": np.sin(t)})
    ...     _ = w.commit({"source": "example"})
    >>> path.read_text().splitlines()[:3]
    ['t,u,y', '0,0,0', '0.1,1,0.09983341664682815']
    >>> read_experiment(path).t.size
    60
    """
    return ExperimentWriter(path, columns)
