"""The real firmware core on this computer: build it as a shared library and drive it.

The emulator runs the very C code a board runs (``firmware/core``), compiled for the host by
``make -C firmware host-lib`` (needs ``make`` and a C compiler) into a cache folder keyed by a
hash of the sources, and loaded with :mod:`ctypes`. :class:`FirmwareCore` is one emulated
board's core: its memory belongs to the instance, so several can run side by side.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from relaytune.exceptions import ExternalToolError, InvalidParameterError

__all__ = ["FirmwareCore", "FirmwareLibrary", "build_firmware_library", "firmware_dir"]

#: sources whose content decides the library (the cache key)
_SOURCES = ("Makefile", "core/rt_frame.c", "core/rt_frame.h", "core/rt_wire.h", "core/rt_core.h",
            "core/rt_core.c", "core/rt_control.c", "core/rt_internal.h", "boards/host/rt_host.c")


def firmware_dir(path: str | os.PathLike[str] | None = None) -> Path:
    """The firmware source folder: `path`, else ``$RELAYTUNE_FIRMWARE``, else the checkout's.

    Raises
    ------
    InvalidParameterError
        If the folder has no ``Makefile`` and ``core/`` (relaytune installed without its
        repository: pass the folder of a checkout).
    """
    if path is None:
        env = os.environ.get("RELAYTUNE_FIRMWARE")
        path = env if env else Path(__file__).resolve().parents[3] / "firmware"
    p = Path(path)
    if not (p / "Makefile").is_file() or not (p / "core" / "rt_core.c").is_file():
        raise InvalidParameterError(
            f"the firmware sources are not in {str(p)!r} (no Makefile and core/rt_core.c); "
            "they live in the firmware/ folder of the relaytune repository: pass that folder "
            "(--firmware DIR, firmware_dir=) or set RELAYTUNE_FIRMWARE."
        )
    return p


def _cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "relaytune" / "firmware"


def build_firmware_library(source: str | os.PathLike[str] | None = None, *,
                           build_dir: str | os.PathLike[str] | None = None,
                           extra_cflags: str = "") -> Path:
    """Compile the firmware core for this computer; return the shared library's path.

    Parameters
    ----------
    source : path-like, optional
        Firmware folder (see :func:`firmware_dir`).
    build_dir : path-like, optional
        Where to build; default a cache folder named after the hash of the sources and
        flags (``$XDG_CACHE_HOME/relaytune/firmware/<hash>``), so a change rebuilds.
    extra_cflags : str
        Extra compiler flags (tests build a board of another protocol version with
        ``-DRT_PROTOCOL_VERSION=2``).

    Raises
    ------
    ExternalToolError
        If ``make`` or the C compiler is missing, or the build fails (its output included).
    """
    src = firmware_dir(source)
    for tool, package in (("make", "make"), (os.environ.get("CC", "cc"), "gcc")):
        if shutil.which(tool) is None:
            raise ExternalToolError(
                f"the emulator compiles the firmware core with `{tool}`, which is not on PATH; "
                f"install it (apt-get install {package})."
            )
    digest = hashlib.sha256(extra_cflags.encode())
    for name in _SOURCES:
        digest.update(name.encode() + b"\0" + (src / name).read_bytes())
    out = Path(build_dir) if build_dir is not None else _cache_root() / digest.hexdigest()[:16]
    lib = out / "host" / "librelaytune_fw.so"
    out.mkdir(parents=True, exist_ok=True)
    # one build at a time per folder (parallel test workers share the cache)
    with open(out / ".lock", "w") as lock:
        _lock(lock)
        if build_dir is None and lib.is_file():
            return lib
        proc = subprocess.run(
            ["make", "-s", "-C", str(src), "host-lib", f"BUILD_DIR={out.resolve()}",
             f"EXTRA_CFLAGS={extra_cflags}"],
            capture_output=True, text=True, check=False,
        )
    if proc.returncode != 0 or not lib.is_file():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        raise ExternalToolError(
            f"building the firmware core failed (make -C {src} host-lib): " + " | ".join(tail))
    return lib


def _lock(fh: IO[Any]) -> None:
    with contextlib.suppress(ImportError):
        import fcntl

        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)


@dataclass(frozen=True, slots=True)
class FirmwareLibrary:
    """A loaded build of the firmware core (the shared library and its entry points)."""

    path: Path
    lib: ctypes.CDLL
    protocol_version: int
    history: int

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None = None) -> FirmwareLibrary:
        """Load `path`, or build (if needed) and load the checkout's firmware."""
        p = Path(path) if path is not None else build_firmware_library()
        lib = ctypes.CDLL(str(p))
        vp = ctypes.c_void_p
        u8, u16, u32, sz = ctypes.c_uint8, ctypes.c_uint16, ctypes.c_uint32, ctypes.c_size_t
        for name, res, args in (
            ("rth_size", sz, ()), ("rth_protocol_version", u32, ()), ("rth_history", u32, ()),
            ("rth_init", None, (vp, ctypes.c_char_p, u16, u16, u16, u16, u32, u32, u8,
                                ctypes.POINTER(ctypes.c_float))),
            ("rth_tick", u16, (vp, u16, u16)), ("rth_overrun", None, (vp,)),
            ("rth_rx", None, (vp, ctypes.c_char_p, sz)), ("rth_tx", sz, (vp, ctypes.c_char_p, sz)),
            ("rth_tx_pending", sz, (vp,)), ("rth_state", u8, (vp,)), ("rth_reason", u8, (vp,)),
            ("rth_output", u16, (vp,)), ("rth_period_us", u32, (vp,)), ("rth_samples", u32, (vp,)),
        ):
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        return cls(path=p, lib=lib, protocol_version=int(lib.rth_protocol_version()),
                   history=int(lib.rth_history()))


class FirmwareCore:
    """One board's firmware core running in this process (see ``firmware/core/rt_core.h``).

    Parameters
    ----------
    library : FirmwareLibrary
    name : str
        Board name reported in HELLO_ACK (up to 12 ASCII characters).
    y_max, u_adc_max, out_max : int
        Full-scale codes of the y ADC, the u ADC and the output (1..65535).
    safe_default : int
        Output code before any configuration.
    min_period, max_period : float
        Sample periods the board accepts, seconds.
    calibration : 6 floats
        ``y_scale, y_offset, out_scale, out_offset, ua_scale, ua_offset``: value = offset +
        scale * code for y, the output and the u ADC channel.
    features : int
        Feature bits (:data:`relaytune.hardware.protocol.FEATURES`).

    Examples
    --------
    >>> core = FirmwareCore(FirmwareLibrary.load(), name="doc")   # doctest: +SKIP
    >>> core.tick(100, 0), core.state                            # doctest: +SKIP
    (0, 0)
    """

    def __init__(self, library: FirmwareLibrary, *, name: str = "emulator", y_max: int = 65535,
                 u_adc_max: int = 65535, out_max: int = 65535, safe_default: int = 0,
                 min_period: float = 1e-4, max_period: float = 60.0,
                 calibration: tuple[float, ...] = (1.0, 0.0, 1.0, 0.0, 1.0, 0.0),
                 features: int = 0x0F) -> None:
        for label, v in (("y_max", y_max), ("u_adc_max", u_adc_max), ("out_max", out_max)):
            if not 1 <= int(v) <= 65535:
                raise InvalidParameterError(f"`{label}` must be a code in 1..65535; got {v!r}.")
        if not 0 <= int(safe_default) <= int(out_max):
            raise InvalidParameterError(
                f"`safe_default` must lie in 0..out_max ({out_max}); got {safe_default!r}.")
        if len(calibration) != 6:
            raise InvalidParameterError(f"`calibration` needs 6 numbers; got {len(calibration)}.")
        self._lib = library.lib
        self.library = library
        self._mem = ctypes.create_string_buffer(int(self._lib.rth_size()))
        cal = (ctypes.c_float * 6)(*map(float, calibration))
        self._lib.rth_init(self._mem, name.encode("ascii")[:12], int(y_max), int(u_adc_max),
                           int(out_max), int(safe_default), round(min_period * 1e6),
                           round(max_period * 1e6), int(features), cal)
        self._txbuf = ctypes.create_string_buffer(4096)

    def tick(self, y: int, u: int = 0) -> int:
        """One sample period: the ADC codes of y and u in, the output code out."""
        return int(self._lib.rth_tick(self._mem, y, u))

    def overrun(self) -> None:
        """Tell the core a sample tick was missed."""
        self._lib.rth_overrun(self._mem)

    def receive(self, data: bytes) -> None:
        """Bytes from the host."""
        if data:
            self._lib.rth_rx(self._mem, data, len(data))

    def transmit(self, max_bytes: int) -> bytes:
        """Up to `max_bytes` queued bytes for the host."""
        n = int(self._lib.rth_tx(self._mem, self._txbuf, min(max_bytes, 4096)))
        return self._txbuf.raw[:n]

    @property
    def tx_pending(self) -> int:
        return int(self._lib.rth_tx_pending(self._mem))

    @property
    def state(self) -> int:
        return int(self._lib.rth_state(self._mem))

    @property
    def reason(self) -> int:
        return int(self._lib.rth_reason(self._mem))

    @property
    def output(self) -> int:
        return int(self._lib.rth_output(self._mem))

    @property
    def period(self) -> float:
        """The configured sample period in seconds (0 before any configuration)."""
        return int(self._lib.rth_period_us(self._mem)) * 1e-6

    @property
    def samples(self) -> int:
        return int(self._lib.rth_samples(self._mem))
