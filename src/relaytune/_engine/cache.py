"""Keep numba's on-disk caches of the engine consistent with its sources.

numba stamps a cached function with the modification time and size of *its own*
source file, and reloads it as long as that file is unchanged. The engine's
functions call each other across files (a relay loop embeds the event step, the
propagators and the generated lean steps), so after an edit of ``events.py`` a
cached relay loop would still run the old event step. :func:`check_sources` keeps
one digest of all engine sources beside the caches and clears every cached engine
function when it changes.

Examples
--------
>>> from relaytune._engine.cache import sources_digest
>>> len(sources_digest())
64
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import numba

__all__ = ["STAMP", "cache_dir", "check_sources", "clear", "sources_digest"]

#: the digest file, beside the cache files
STAMP = "relaytune-engine-sources.sha256"
_HERE = Path(__file__).resolve().parent


#: engine files that hold no compiled code (plain data): editing them keeps the caches
_NOT_COMPILED = frozenset({"catalog.py"})


def sources_digest() -> str:
    """SHA-256 of every engine source file (names and contents) and of the numba version."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(p for p in _HERE.glob("*.py") if p.name not in _NOT_COMPILED):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def cache_dir() -> Path:
    """The folder numba caches the engine's functions in (honours ``NUMBA_CACHE_DIR``)."""
    from numba.core.caching import FunctionCache

    # numba places a function's cache by its source folder (and NUMBA_CACHE_DIR): that of
    # any function of this folder is the engine's; asked without defining a kernel
    return Path(FunctionCache(sources_digest).cache_path)


def clear(folder: Path | None = None) -> int:
    """Delete the cached engine functions (``*.nbi``, ``*.nbc``); return how many files went."""
    folder = cache_dir() if folder is None else folder
    removed = 0
    for path in folder.glob("*.nb[ic]"):
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed += 1
    return removed


def check_sources(folder: Path | None = None) -> bool:
    """Clear the engine's cached functions if any engine source changed since they were made.

    Returns True when caches were cleared. A cache folder that cannot be read or written
    is left alone (numba then compiles in memory, which is always correct).
    """
    try:
        folder = cache_dir() if folder is None else folder
        digest = sources_digest()
        stamp = folder / STAMP
        if stamp.is_file() and stamp.read_text(encoding="ascii").strip() == digest:
            return False
        cleared = clear(folder) > 0
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{STAMP}.", dir=folder)
        try:
            with os.fdopen(fd, "w", encoding="ascii") as fh:
                fh.write(digest + "\n")
            os.replace(tmp, stamp)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        return cleared
    except OSError:
        return False


def main() -> int:
    """Delete the engine's compiled kernels wherever numba keeps them (``make clean``)."""
    folder = cache_dir()
    removed = clear(folder)
    with contextlib.suppress(FileNotFoundError):
        (folder / STAMP).unlink()
    sys.stdout.write(f"removed {removed} cached kernel files from {folder}\n")
    return 0
