"""Headless Chromium driven over its DevTools protocol on a pipe (stdlib only, no network port).

``chromium --remote-debugging-pipe`` reads protocol commands from file descriptor 3 and
writes replies and events to descriptor 4, each a JSON text ended by a NUL byte. This
module starts the browser with those two pipes (a two-line Python launcher moves them to 3
and 4; a shell cannot name descriptors above 9),
sends commands, collects events, and offers what the report's browser test needs: open
a page at a given width, evaluate a measurement, capture screenshots of regions.
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Self

#: flags for a quiet, offline headless browser (no first-run UI, no background traffic)
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--disable-default-apps", "--mute-audio",
    "--remote-debugging-pipe",
)


#: run in the child: put the two pipe ends on descriptors 3 and 4, then become the browser
_LAUNCH = ("import os, sys; r, w = int(sys.argv[1]), int(sys.argv[2]); os.dup2(r, 3); "
           "os.dup2(w, 4); os.close(r); os.close(w); os.execv(sys.argv[3], sys.argv[3:])")


def _above_four(fd: int) -> int:
    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 5)
    os.close(fd)
    return high


def artifacts_root() -> Path:
    """Where tests keep artefacts: ``$RELAYTUNE_ARTIFACTS``, else ``test-artifacts/`` at the repo root."""
    env = os.environ.get("RELAYTUNE_ARTIFACTS")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "test-artifacts"


class BrowserError(RuntimeError):
    """The browser did not answer, or answered with a protocol error."""


class Chromium:
    """One headless Chromium process; use as a context manager.

    Parameters
    ----------
    executable : str
        Path of the chromium binary.
    profile : path
        An empty directory for the browser profile (``--user-data-dir``).
    timeout : float
        Seconds to wait for any one reply.
    """

    def __init__(self, executable: str, profile: Path, *, timeout: float = 60.0) -> None:
        self.timeout = timeout
        self.events: list[dict[str, Any]] = []
        self._next_id = 0
        self._buffer = b""
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        # the child's ends go above 4 first, so that moving them to 3 and 4 cannot clobber one
        cmd_r, out_w = (_above_four(fd) for fd in (cmd_r, out_w))
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (lives as long as the browser; closed in close())
        argv = [executable, *FLAGS, f"--user-data-dir={profile}", "about:blank"]
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _LAUNCH, str(cmd_r), str(out_w), *argv],
            pass_fds=(cmd_r, out_w), stdin=subprocess.DEVNULL, stdout=self._log,
            stderr=self._log,
        )
        os.close(cmd_r)
        os.close(out_w)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End the browser (politely, then by force) and free the pipes."""
        if self.proc.poll() is None:
            with contextlib.suppress(BrowserError, OSError):
                self.send("Browser.close", timeout=10.0)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10.0)
        for fd in (self._cmd_w, self._out_r):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._log.close()

    def log_tail(self, n: int = 3000) -> str:
        """The end of the browser's own stdout/stderr (for failure messages)."""
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")[-n:]

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError("no reply from chromium in time; its log:\n" + self.log_tail())
            ready, _, _ = select.select([self._out_r], [], [], min(left, 1.0))
            if not ready:
                if self.proc.poll() is not None:
                    raise BrowserError(f"chromium exited ({self.proc.returncode}):\n{self.log_tail()}")
                continue
            chunk = os.read(self._out_r, 1 << 20)
            if not chunk:
                raise BrowserError(f"chromium closed the pipe:\n{self.log_tail()}")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def send(self, method: str, params: dict[str, Any] | None = None, *,
             session: str | None = None, timeout: float | None = None) -> dict[str, Any]:
        """Send one command and return its result (events that arrive meanwhile are kept)."""
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self.events.append(reply)

    def wait_event(self, method: str, *, session: str | None = None) -> dict[str, Any]:
        """Wait for the next event `method` (of `session`) not yet seen."""
        deadline = time.monotonic() + self.timeout
        while True:
            for i, ev in enumerate(self.events):
                if ev.get("method") == method and (session is None or ev.get("sessionId") == session):
                    return self.events.pop(i)
            reply = self._read_message(deadline)
            if "method" in reply:
                self.events.append(reply)

    def open_page(self, url: str, width: int, *, height: int = 900) -> Page:
        """A new tab of `width` x `height` CSS pixels (mobile below 600 px) showing `url`."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable", session=session)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600},
                  session=session)
        self.send("Page.navigate", {"url": url}, session=session)
        self.wait_event("Page.loadEventFired", session=session)
        return Page(self, session, width)


class Page:
    """One open tab: evaluate JavaScript in it, capture screenshots, read its problems."""

    def __init__(self, browser: Chromium, session: str, width: int) -> None:
        self.browser, self.session, self.width = browser, session, width

    def evaluate(self, expression: str) -> Any:
        """The value of `expression` (a promise is awaited); a thrown error fails."""
        res = self.browser.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                     "awaitPromise": True}, session=self.session)
        if "exceptionDetails" in res:
            raise BrowserError(f"script failed: {res['exceptionDetails']}")
        return res["result"].get("value")

    def screenshot(self, path: Path, *, top: float, height: float) -> Path:
        """A PNG of the page's full width from `top` (CSS px) over `height`."""
        clip = {"x": 0, "y": top, "width": self.width, "height": max(height, 1.0), "scale": 1}
        data = self.browser.send("Page.captureScreenshot",
                                 {"format": "png", "clip": clip, "captureBeyondViewport": True},
                                 session=self.session)["data"]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))
        return path

    def problems(self) -> list[str]:
        """Console errors and warnings, uncaught exceptions, failed loads and network requests."""
        out = []
        for ev in self.browser.events:
            if ev.get("sessionId") != self.session:
                continue
            method, params = ev.get("method"), ev.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "warning",
                                                                                "assert"):
                args = " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"])
                out.append(f"console.{params['type']}: {args}")
            elif method == "Runtime.exceptionThrown":
                out.append(f"exception: {params['exceptionDetails'].get('text')}")
            elif method == "Log.entryAdded" and params["entry"].get("level") in ("error", "warning"):
                out.append(f"log {params['entry']['level']}: {params['entry'].get('text')}")
            elif method == "Network.loadingFailed":
                out.append(f"load failed: {params.get('errorText')}")
            elif method == "Network.requestWillBeSent":
                url = params["request"]["url"]
                if not url.startswith(("data:", "file:", "about:")):
                    out.append(f"network request: {url}")
        return out
