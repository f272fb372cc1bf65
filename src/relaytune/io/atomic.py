"""Atomic file output: write to temporaries beside the targets, then rename them into place.

An interrupted run (an exception, Ctrl-C, SIGTERM, a full disk) therefore leaves either
the old files or the complete new ones, never half a file and no temporary behind.

* :func:`atomic_path` / :func:`atomic_write`: one file.
* :func:`atomic_paths`: several files that belong together (an experiment and its JSON
  sidecar). All are written completely first; only then are they renamed, in the order
  given, with SIGINT and SIGTERM held back until the last rename is done. If a rename
  fails, the files already renamed are put back as they were (each replaced file is
  kept under a hard link until the set is complete), so the set is replaced as a whole
  or not at all.
* :func:`atomic_directory`: a folder written as a new sibling and swapped in (a model
  folder): the old folder stays whole until the new one is complete.
* :func:`check_output`: refuse an output path that cannot be written (NUL byte, empty,
  a directory, below a file) or that is one of the command's input files.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

from relaytune.exceptions import InvalidParameterError

__all__ = ["atomic_directory", "atomic_path", "atomic_paths", "atomic_write", "atomic_write_bytes",
           "atomic_write_text", "check_output"]

#: longest file-name component most file systems accept (bytes)
_NAME_MAX = 255


def check_output(path: Any, *, name: str = "out",
                 inputs: Sequence[str | os.PathLike[str]] = (),
                 companions: Sequence[str | os.PathLike[str]] = ()) -> Path:
    """Validate an output file path; return it as a Path.

    Parameters
    ----------
    path : str or path-like
        The file to be written.
    name : str
        How the caller calls it in messages (``'out'`` from Python, ``'--out'`` from the CLI).
    inputs : sequence of path-like
        Files the command reads: writing over one of them would destroy the data it
        was made from, so that is refused.
    companions : sequence of path-like
        Further files written with `path` (its sidecar); checked against `inputs` too.

    Raises
    ------
    InvalidParameterError
        If `path` is not a path, is empty, holds a NUL byte, names a directory, lies below
        a file, has a component longer than 255 bytes, or is (or its companion is) one of
        `inputs`.

    Examples
    --------
    >>> check_output("run.csv").name
    'run.csv'
    >>> try:
    ...     check_output("a\\x00b.csv")
    ... except InvalidParameterError as err:
    ...     print(err)
    `out` must be a file path without NUL bytes; got 'a\\x00b.csv'.
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise InvalidParameterError(
            f"`{name}` must be a file path (str or pathlib.Path); got {path!r} ({type(path).__name__})."
        )
    text = os.fspath(path)
    if not isinstance(text, str) or not text.strip():
        raise InvalidParameterError(f"`{name}` must be a file name; got {text!r}.")
    if "\x00" in text:
        raise InvalidParameterError(f"`{name}` must be a file path without NUL bytes; got {text!r}.")
    target = Path(text)
    long = [part for part in target.parts if len(os.fsencode(part)) > _NAME_MAX]
    if long:
        raise InvalidParameterError(
            f"`{name}`: the name {long[0][:40]!r}... is longer than {_NAME_MAX} bytes; shorten it."
        )
    if target.is_dir():
        raise InvalidParameterError(
            f"`{name}` {text!r} is a directory; give a file name inside it, e.g. "
            f"{str(target / ('run' + (target.suffix or '.csv')))!r}."
        )
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidParameterError(
                    f"`{name}` {text!r} lies below {str(parent)!r}, which is a file, not a folder."
                )
            break
    for out in (target, *(Path(c) for c in companions)):
        for src in inputs:
            if _same_file(out, Path(src)):
                what = "" if out == target else f" (its companion file {str(out)!r})"
                raise InvalidParameterError(
                    f"`{name}` {text!r}{what} is the input file {os.fspath(src)!r}; writing it would "
                    f"destroy the data it is made from: give `{name}` another file name."
                )
    return target


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the duration (main thread only), then deliver them.

    Renaming a set of files takes microseconds; a signal in the middle would leave the
    set half renamed. The signal is recorded and re-delivered to the previous handler
    when the block ends, so Ctrl-C and SIGTERM still act, just after the renames.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    wanted = [s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None)) if s is not None]
    previous = {}
    for sig in wanted:
        previous[sig] = signal.getsignal(sig)
        signal.signal(sig, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for sig in wanted:
            signal.signal(sig, previous[sig])
        for signum in dict.fromkeys(pending):
            handler = previous[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), signum)


def _tempfile(target: Path) -> Path:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    return Path(name)


def _finish(tmp: Path) -> None:
    """Give a temporary the permissions a plain open() would, and flush it to disk."""
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())


def _backup(target: Path) -> Path | None:
    """A hard link keeping the file `target` names alive under a hidden name (None: no file)."""
    if not target.is_file() or target.is_symlink():
        return None
    for _ in range(100):
        link = target.with_name(f".{target.name[:200]}.{secrets.token_hex(4)}.old")
        try:
            os.link(target, link)
            return link
        except FileExistsError:
            continue
        except OSError:  # no hard links on this file system: copy instead
            shutil.copy2(target, link)
            return link
    raise FileExistsError(f"cannot create a backup name beside {target}")


def _fsync_dir(directory: Path) -> None:
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _commit(pairs: list[tuple[Path, Path]]) -> None:
    """Rename each temporary onto its target in order; on any failure restore the targets."""
    done: list[tuple[Path, Path | None]] = []
    backups: list[Path] = []
    with _signals_held():
        try:
            for tmp, target in pairs:
                old = _backup(target)
                if old is not None:
                    backups.append(old)
                os.replace(tmp, target)
                done.append((target, old))
        except BaseException:
            for target, old in reversed(done):
                with contextlib.suppress(OSError):
                    if old is not None:
                        os.replace(old, target)
                    else:
                        target.unlink()
            raise
        finally:
            for old in backups:
                with contextlib.suppress(OSError):
                    old.unlink()
    for parent in dict.fromkeys(t.parent for _, t in pairs):
        _fsync_dir(parent)


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str]) -> Iterator[tuple[Path, ...]]:
    """Yield one temporary path per target; rename them all into place when the block succeeds.

    The targets are renamed in the order given (put the file that marks the set as
    present, e.g. the data file beside its sidecar, last). On an exception inside the
    block nothing is renamed and every temporary is removed; if a rename fails, the
    targets already renamed are restored.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_paths(d / "run.csv.json", d / "run.csv") as (side, data):
    ...     _ = side.write_text("{}")
    ...     _ = data.write_text("t,y")
    >>> sorted(p.name for p in d.iterdir())
    ['run.csv', 'run.csv.json']
    """
    targets = [Path(p) for p in paths]
    temps: list[Path] = []
    try:
        for target in targets:
            temps.append(_tempfile(target))
        yield tuple(temps)
        for tmp in temps:
            _finish(tmp)
        _commit(list(zip(temps, targets, strict=True)))
    finally:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path in the target's directory; rename it onto `path` on success.

    Use this for writers that want a file name (pandas, skops, XGBoost). On any
    exception (also KeyboardInterrupt and the CLI's SIGTERM) the temporary file is
    removed and the target is untouched.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "x.txt") as tmp:
    ...     _ = tmp.write_text("done")
    >>> (d / "x.txt").read_text()
    'done'
    """
    with atomic_paths(path) as (tmp,):
        yield tmp


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a new empty folder beside `path`; swap it in for `path` when the block succeeds.

    The old folder (if any) is renamed aside, the new one renamed to `path`, then the old
    one deleted; SIGINT/SIGTERM are held back during the two renames and a failed second
    rename puts the old folder back. A crash of the whole machine between the two renames
    leaves the old folder complete under ``.NAME.<random>.old`` beside `path`. On an
    exception inside the block the new folder is deleted and `path` is untouched. The
    caller decides beforehand whether an existing `path` may be replaced.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "model"
    >>> with atomic_directory(d) as tmp:
    ...     _ = (tmp / "manifest.json").write_text("{}")
    >>> [p.name for p in d.iterdir()]
    ['manifest.json']
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    new = Path(tempfile.mkdtemp(prefix=f".{target.name[:200]}.", suffix=".new", dir=target.parent))
    old: Path | None = None
    try:
        yield new
        umask = os.umask(0)
        os.umask(umask)
        new.chmod(0o777 & ~umask)
        with _signals_held():
            if target.exists() or target.is_symlink():
                old = target.with_name(f".{target.name[:200]}.{secrets.token_hex(4)}.old")
                os.replace(target, old)
            try:
                os.replace(new, target)
            except BaseException:
                if old is not None:
                    os.replace(old, target)
                    old = None
                raise
        _fsync_dir(target.parent)
    finally:
        shutil.rmtree(new, ignore_errors=True)
        if old is not None:
            if old.is_dir() and not old.is_symlink():
                shutil.rmtree(old, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    old.unlink()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file for writing; it replaces `path` only when the block succeeds."""
    if "w" not in mode:
        raise InvalidParameterError(f"`mode` of atomic_write must be a write mode such as 'w' or 'wb'; got {mode!r}.")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically and return the path."""
    with atomic_write(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write `data` to `path` atomically and return the path."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return Path(path)
