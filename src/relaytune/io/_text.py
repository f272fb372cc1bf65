"""Shared low-level reading of delimited numeric text (experiment CSVs, oscilloscope exports).

Every failure becomes an :class:`InvalidDataError` that names the file, the line and the
column, so that a user can open the file at that line and see the problem.
"""

from __future__ import annotations

import codecs
import io as _io
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import overload

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError

__all__ = [
    "PARQUET_MAGIC",
    "RowLabels",
    "check_finite",
    "decode_text",
    "existing_file",
    "parse_columns",
    "read_text",
    "sniff_delimiter",
    "split_fields",
]

PARQUET_MAGIC = b"PAR1"
_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"),
    (codecs.BOM_UTF8, "utf-8-sig"), (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"),
)
# C0 control characters other than tab, LF, VT, FF, CR (and the EOF mark some DOS tools append)
_BINARY = re.compile(r"[\x00-\x08\x0e-\x19\x1b-\x1f\x7f]")
_BINARY_BYTES = bytes([*range(0x09), *range(0x0E, 0x1A), *range(0x1B, 0x20), 0x7F])
#: how many offending rows an error message lists
SHOW_ROWS = 5


class RowLabels(Sequence[str]):
    """Names of data rows for messages, made only when a message needs them.

    ``RowLabels(range(5, 9))[0] == 'row 1 (line 5)'``; without line numbers (Parquet),
    ``RowLabels(None, 4)[0] == 'row 0'`` (the DataFrame index).
    """

    def __init__(self, line_numbers: Sequence[int] | None, n: int | None = None) -> None:
        self._lines = line_numbers
        self._n = len(line_numbers) if line_numbers is not None else int(n or 0)

    def __len__(self) -> int:
        return self._n

    @overload
    def __getitem__(self, i: int) -> str: ...
    @overload
    def __getitem__(self, i: slice) -> list[str]: ...
    def __getitem__(self, i: int | slice) -> str | list[str]:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        i = int(i)
        if self._lines is None:
            return f"row {i}"
        return f"row {i + 1} (line {self._lines[i]})"


def existing_file(path: str | os.PathLike[str], *, name: str = "path") -> Path:
    """Return `path` as a Path to an existing regular file or raise InvalidParameterError."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidParameterError(
            f"`{name}` must be a file path; got {path!r} ({type(path).__name__})."
        )
    if "\x00" in os.fspath(path):
        raise InvalidParameterError(f"`{name}` must be a file path without NUL bytes; got {path!r}.")
    p = Path(path)
    if not p.exists():
        raise InvalidParameterError(f"`{name}` {str(p)!r} does not exist; check the file name.")
    if not p.is_file():
        raise InvalidParameterError(f"`{name}` {str(p)!r} is not a regular file (a directory?).")
    return p


def read_text(path: Path, *, encoding: str | None = None) -> str:
    """Read a text file, detecting BOM-marked encodings; refuse empty, binary or mis-encoded files."""
    return decode_text(path.read_bytes(), path.name, encoding=encoding)


def decode_text(data: bytes, name: str, *, encoding: str | None = None, param: str = "path") -> str:
    """Decode the bytes of a text file (see :func:`read_text`); `name` and `param` (how the
    caller's option is called, e.g. ``'DATA'``) are for messages.

    Without `encoding`: a byte-order mark decides (UTF-8/16/32), else UTF-8; a file that
    is not UTF-8 but has no NUL bytes is a Windows export: it is read as cp1252 (Latin-1
    for the five bytes cp1252 leaves undefined), with a DataWarning, since only its header
    and comments can hold such characters.

    Examples
    --------
    >>> decode_text(b"t,y\\n0,1\\n", "run.csv")
    't,y\\n0,1\\n'
    """
    if not data.strip():
        raise InvalidDataError(
            f"`{param}` {name!r} is empty ({len(data)} bytes); export the data again."
        )
    if data.startswith(PARQUET_MAGIC):
        raise InvalidDataError(
            f"`{param}` {name!r} is a Parquet file, not text; give it the suffix .parquet."
        )
    if encoding is None:
        enc = "utf-8"
        for bom, bom_name in _BOMS:
            if data.startswith(bom):
                enc = bom_name
                break
    else:
        enc = encoding
    try:
        text = data.decode(enc)
    except LookupError:
        raise InvalidParameterError(f"`encoding` {encoding!r} is not a known text encoding.") from None
    except UnicodeDecodeError as err:
        if b"\x00" in data[:4096]:
            raise InvalidDataError(
                f"`{param}` {name!r} is binary (NUL bytes), not a CSV text file; export it as "
                "CSV or, for Parquet, use the suffix .parquet."
            ) from None
        line = data[: err.start].count(b"\n") + 1
        if encoding is not None or enc != "utf-8":
            raise InvalidDataError(
                f"`{param}` {name!r} is not valid {enc} text: byte 0x{data[err.start]:02x} at "
                f"offset {err.start} (line {line}). Re-save the file as UTF-8."
            ) from None
        try:
            text, enc = data.decode("cp1252"), "cp1252"
        except UnicodeDecodeError:
            text, enc = data.decode("latin-1"), "latin-1"
        if _BINARY.search(text) is None:
            warnings.warn(
                f"{name}: not UTF-8 (byte 0x{data[err.start]:02x} on line {line}); read as {enc}, "
                "the usual encoding of Windows exports. If the header reads wrong, re-save the "
                "file as UTF-8.",
                DataWarning, stacklevel=3,
            )
    ascii_compatible = enc.replace("-", "").lower() in ("utf8", "utf8sig", "cp1252", "latin1",
                                                         "iso88591", "ascii")
    if ascii_compatible and len(data.translate(None, _BINARY_BYTES)) == len(data):
        return text.replace("\x1a", "")  # fast path: no control characters at all
    m = _BINARY.search(text)
    if m is not None:
        line = text.count("\n", 0, m.start()) + 1
        raise InvalidDataError(
            f"`{param}` {name!r} holds binary data (control character "
            f"0x{ord(m.group()):02x} on line {line}), not CSV text; export the data as CSV."
        )
    return text.replace("\x1a", "")


def sniff_delimiter(line: str) -> str | None:
    """The field delimiter of a line: tab, else ';', else ',', else whitespace (None).

    Tab and ';' win over ',' because a comma may be a decimal mark ('1,5;2,0').
    """
    for d in ("\t", ";", ","):
        if d in line:
            return d
    return None


def split_fields(line: str, delimiter: str | None) -> list[str]:
    """Split one line into stripped, unquoted fields (at least one, maybe empty)."""
    parts = (line.split(delimiter) if delimiter else line.split()) or [""]
    return [p.strip().strip('"').strip("'").strip() for p in parts]


def _float_column(cells: list[str], label: str, labels: Sequence[str], source: str,
                  ) -> NDArray[np.float64]:
    try:
        return np.array(cells, dtype=np.float64)
    except ValueError:
        pass
    bad: list[int] = []
    for i, cell in enumerate(cells):
        try:
            float(cell)
        except ValueError:
            bad.append(i)
    if not bad:  # pragma: no cover - numpy and float() agree on every string we know of
        raise InvalidDataError(f"{source}: column `{label}` is not numeric.")
    first = bad[0]
    what = "an empty cell" if cells[first] == "" else f"the non-numeric cell {cells[first]!r}"
    more = "" if len(bad) == 1 else f" ({len(bad)} such cells in all)"
    hint = ""
    if first == 0 and cells[0] and not cells[0][0].isdigit():
        hint = (" A row of units or an oscilloscope export? Read scope files with read_scope "
                "(relaytune import-scope).")
    raise InvalidDataError(
        f"{source}: column `{label}` has {what} at {labels[first]}{more}. Every cell of a "
        "data column must be a number; delete or fix that row (use '.' as the decimal mark)."
        + hint
    )


def parse_columns(lines: Sequence[str], line_numbers: Sequence[int], delimiter: str | None,
                  n_fields: int, wanted: dict[str, int], source: str,
                  ) -> tuple[dict[str, NDArray[np.float64]], RowLabels]:
    """Parse the data lines of a table into float columns.

    `wanted` maps an output label to a field index. Returns the columns and a label per
    row (``'row 3 (line 5)'``) for later messages. Fast path: pandas' C parser (exact
    round-trip floats); on any irregularity the slow path finds the offending line.
    """
    labels = RowLabels(line_numbers)
    if not lines:
        raise InvalidDataError(f"{source}: the header is not followed by any data rows.")
    fast = _parse_fast(lines, delimiter, n_fields, wanted)
    if fast is not None:
        return fast, labels
    rows = [split_fields(ln, delimiter) for ln in lines]
    for i, row in enumerate(rows):
        # a trailing delimiter (Rigol, Tektronix) leaves an empty last field: tolerated
        while len(row) > n_fields and row[-1] == "":
            row.pop()
        if len(row) < max(wanted.values()) + 1 or len(row) > n_fields:
            raise InvalidDataError(
                f"{source}: {labels[i]} has {len(row)} fields but the header has {n_fields}; "
                "fix or delete that row (a truncated export?)."
            )
    out = {}
    for label, j in wanted.items():
        cells = [r[j] for r in rows]
        if delimiter != "," and any("," in c and "." not in c for c in cells[:1000]):
            # a decimal comma ('1,5'), as European spreadsheet and logger exports write
            cells = [c.replace(",", ".") for c in cells]
        out[label] = _float_column(cells, label, labels, source)
    return out, labels


def _parse_fast(lines: Sequence[str], delimiter: str | None, n_fields: int,
                wanted: dict[str, int]) -> dict[str, NDArray[np.float64]] | None:
    body = "\n".join(lines)
    try:
        frame = pd.read_csv(
            _io.StringIO(body), header=None, sep=delimiter if delimiter else r"\s+",
            engine="c", skipinitialspace=True, skip_blank_lines=False,
        )
    except Exception:  # noqa: BLE001 - any parser complaint: the slow path explains it
        return None
    if frame.shape[0] != len(lines) or frame.shape[1] > n_fields + 1:
        return None
    if frame.shape[1] == n_fields + 1 and not frame.iloc[:, -1].isna().all():
        return None
    out: dict[str, NDArray[np.float64]] = {}
    for label, j in wanted.items():
        if j >= frame.shape[1]:
            return None
        col = frame.iloc[:, j]
        if col.dtype.kind not in "fiu":
            return None
        arr = col.to_numpy(dtype=np.float64)
        if not np.isfinite(arr).all():
            return None  # the slow path tells empty cells from NaN text
        out[label] = arr
    return out


def check_finite(arrays: dict[str, NDArray[np.float64]], labels: Sequence[str], source: str,
                 ) -> None:
    """Raise InvalidDataError naming the rows where a column holds NaN or inf."""
    for name, arr in arrays.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            shown = ", ".join(labels[i] for i in bad[:SHOW_ROWS])
            more = f" and {bad.size - SHOW_ROWS} more" if bad.size > SHOW_ROWS else ""
            raise InvalidDataError(
                f"{source}: column `{name}` holds {bad.size} NaN or infinite value(s), at "
                f"{shown}{more}. Remove those rows or interpolate the values before analysis."
            )
