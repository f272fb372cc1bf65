"""One home for writing a benchmark's results into ``docs/benchmarks.md``.

Each benchmark owns one ``## name`` section; :func:`write_section` replaces it (or
appends it) atomically and leaves every other section as it was.
"""

from __future__ import annotations

import re
from pathlib import Path

from relaytune.io import atomic_write_text

DOC = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"

__all__ = ["DOC", "write_section"]


def write_section(name: str, body: str, path: Path = DOC) -> None:
    """Replace the ``## name`` section of `path` with `body` (appended when absent)."""
    old = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n"
    section = f"## {name}\n\n{body.strip()}\n"
    pattern = re.compile(rf"^## {re.escape(name)}\n.*?(?=^## |\Z)", re.DOTALL | re.MULTILINE)
    new = pattern.sub(lambda _: section + "\n", old) if pattern.search(old) else old.rstrip() + "\n\n" + section
    atomic_write_text(path, new)
