"""Experiment CSV files as tables: the header, the delimiter, and the columns as floats.

A long record is parsed from one buffer by pandas' C parser; anything irregular
(a short row, text in a number column, date-times, old Mac line ends) goes line by
line through :func:`relaytune.io._text.parse_columns`, which names the offending line.
"""

from __future__ import annotations

import io as _io
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from relaytune.exceptions import InvalidDataError
from relaytune.io._text import RowLabels, decode_text, parse_columns, sniff_delimiter, split_fields
from relaytune.io._time import looks_like_datetime

__all__ = ["Table", "read_csv_table"]

#: column names, a getter of the columns by role, and a label per row (for messages)
Table = tuple[list[str], Callable[[dict[str, str]], dict[str, Any]], Sequence[str]]


def read_csv_table(raw: bytes, name: str, source: str, encoding: str | None) -> Table:
    """The table of a CSV experiment file's bytes (decoded with `encoding`, else detected)."""
    text = decode_text(raw, name, encoding=encoding)
    split = _split_body(text)
    if split is None:  # old Mac line ends, or a header after 64 kB of comments
        return _read_csv_lines(text, source)
    k, names, delim, body = split
    header_line = k + 1
    _check_header(names, header_line, source)
    if not body:
        raise InvalidDataError(f"{source}: the header (line {header_line}) has no data rows after it.")
    n_body = body.count("\n") + 1
    numbers = range(header_line + 1, header_line + 1 + n_body)
    labels = RowLabels(numbers)

    def getter(roles: dict[str, str]) -> dict[str, Any]:
        wanted = {r: names.index(c) for r, c in roles.items()}
        first = split_fields((body[:body.find("\n")] if "\n" in body else body).rstrip("\r"), delim)
        j = wanted["t"]
        if not (j < len(first) and looks_like_datetime(first[j])):
            # a long record is parsed from one buffer: no list of line strings, no copy as
            # text (a 5 M-row log took 1.5 GB that way, three times pandas' own)
            fast = _parse_fast_buffer(body, n_body, delim, len(names), wanted)
            if fast is not None:
                return fast
        return _csv_getter(body.splitlines(), numbers, names, delim, source)(roles)

    return names, getter, labels


def _split_body(text: str) -> tuple[int, list[str], str | None, str] | None:
    """``(header index, names, delimiter, body)`` with the body one string; None to split by lines."""
    if "\r" in text and "\n" not in text:
        return None
    pos, k = 0, 0
    while True:
        end = text.find("\n", pos)
        line = text[pos:] if end < 0 else text[pos:end]
        if line.strip() and not line.lstrip().startswith("#"):
            break
        if end < 0 or pos > 65536:
            return None
        pos, k = end + 1, k + 1
    delim = sniff_delimiter(line.rstrip("\r"))
    names = split_fields(line.rstrip("\r"), delim)
    body = "" if end < 0 else text[end + 1:]
    while body:  # trailing blank lines are not rows (a last row's own fields are kept)
        last = body.rfind("\n")
        if body[last + 1:].strip():
            break
        body = body[:max(last, 0)]
    return k, names, delim, body.removesuffix("\r")


def _parse_fast_buffer(body: str, n_lines: int, delimiter: str | None, n_fields: int,
                       wanted: dict[str, int]) -> dict[str, NDArray[np.float64]] | None:
    """pandas' C parser over the body as bytes (what :func:`parse_columns` does with lines)."""
    try:
        frame = pd.read_csv(
            _io.BytesIO(body.encode("utf-8")), header=None,
            sep=delimiter if delimiter else r"\s+", engine="c", skipinitialspace=True,
            skip_blank_lines=False,
        )
    except Exception:  # noqa: BLE001 - any parser complaint: the line-by-line path explains it
        return None
    if frame.shape[0] != n_lines or frame.shape[1] > n_fields + 1:
        return None
    if frame.shape[1] == n_fields + 1 and not frame.iloc[:, -1].isna().all():
        return None
    out: dict[str, NDArray[np.float64]] = {}
    for label, j in wanted.items():
        if j >= frame.shape[1] or frame.iloc[:, j].dtype.kind not in "fiu":
            return None
        arr = frame.iloc[:, j].to_numpy(dtype=np.float64)
        if not np.isfinite(arr).all():
            return None  # the line-by-line path tells empty cells from NaN text
        out[label] = arr
    return out


def _read_csv_lines(text: str, source: str) -> Table:
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise InvalidDataError(f"{source} has only comments and blank lines, no header row.")
    delim = sniff_delimiter(lines[k])
    names = split_fields(lines[k], delim)
    header_line = k + 1
    _check_header(names, header_line, source)
    while lines and not lines[-1].strip():
        lines.pop()
    body = lines[k + 1:]
    if len(body) == 0:
        raise InvalidDataError(f"{source}: the header (line {header_line}) has no data rows after it.")
    numbers = range(header_line + 1, header_line + 1 + len(body))
    return names, _csv_getter(body, numbers, names, delim, source), RowLabels(numbers)


def _csv_getter(body: list[str], numbers: range, names: list[str], delim: str | None,
                source: str) -> Callable[[dict[str, str]], dict[str, Any]]:
    def getter(roles: dict[str, str]) -> dict[str, Any]:
        wanted = {r: names.index(c) for r, c in roles.items()}
        j = wanted["t"]
        first = split_fields(body[0], delim)
        if j < len(first) and looks_like_datetime(first[j]):
            del wanted["t"]
            cols, _ = parse_columns(body, numbers, delim, len(names), wanted, source)
            cells = []
            for line in body:
                fields = split_fields(line, delim)
                cells.append(fields[j] if j < len(fields) else "")
            cols["t"] = np.array(cells, dtype=object)
            return cols
        cols, _ = parse_columns(body, numbers, delim, len(names), wanted, source)
        return cols

    return getter


def _check_header(names: list[str], line: int, source: str) -> None:
    numeric = 0
    for n in names:
        try:
            float(n)
            numeric += 1
        except ValueError:
            pass
    if numeric == len(names):
        raise InvalidDataError(
            f"{source}: line {line} is numbers, not a header; add a header row such as 't,u,y'."
        )
    seen: set[str] = set()
    for n in names:
        if n and n in seen:
            raise InvalidDataError(f"{source}: the header (line {line}) repeats the column {n!r}.")
        seen.add(n)
