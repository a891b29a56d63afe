"""A headless Chromium driven over the DevTools protocol (no driver download, no selenium):
open a page, evaluate JavaScript in it, take screenshots.

Debian's ``chromium`` started with ``--remote-debugging-port=0`` writes the port it chose
to ``DevToolsActivePort`` in its profile directory; the page's websocket comes from
``/json/list``; tornado (which bokeh brings) speaks the websocket.
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM_NAMES = ("chromium", "chromium-browser")


def chromium_path() -> str | None:
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


class Browser:
    """One headless Chromium with one tab, for one test."""

    def __init__(self, width: int = 1400, height: int = 1700, start_timeout_s: float = 60.0):
        exe = chromium_path()
        if exe is None:
            raise RuntimeError("no chromium on PATH")
        self.profile = Path(tempfile.mkdtemp(prefix="scope-chromium-"))
        self.proc = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-dev-shm-usage", "--remote-debugging-port=0",
             "--remote-allow-origins=*", f"--user-data-dir={self.profile}",
             f"--window-size={width},{height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = self.profile / "DevToolsActivePort"
        deadline = time.monotonic() + start_timeout_s
        while not (port_file.is_file() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.2)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30) as r:
            tabs = [t for t in json.load(r) if t.get("type") == "page"]
        self._ws_url = tabs[0]["webSocketDebuggerUrl"]
        self._loop = asyncio.new_event_loop()
        self._ws: Any = self._loop.run_until_complete(self._connect())
        self._id = 0

    async def _connect(self) -> Any:
        from tornado.websocket import websocket_connect

        return await websocket_connect(self._ws_url, max_message_size=256 << 20)

    def send(self, method: str, timeout_s: float = 60.0, **params: Any) -> dict[str, Any]:
        self._id += 1
        msg_id = self._id

        async def call() -> dict[str, Any]:
            await self._ws.write_message(json.dumps({"id": msg_id, "method": method,
                                                     "params": params}))
            while True:
                raw = await self._ws.read_message()
                if raw is None:
                    raise RuntimeError("chromium closed the DevTools connection")
                reply = json.loads(raw)
                if reply.get("id") == msg_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})

        return self._loop.run_until_complete(asyncio.wait_for(call(), timeout_s))

    def open(self, url: str) -> None:
        self.send("Page.enable")
        self.send("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        res = self.send("Runtime.evaluate", expression=expression, returnByValue=True,
                        awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expression}: {res['exceptionDetails']}")
        return res.get("result", {}).get("value")

    def wait_for(self, expression: str, timeout_s: float = 120.0) -> Any:
        """Poll ``expression`` until it is truthy (a generous wait, never a timing check)."""
        deadline = time.monotonic() + timeout_s
        value = None
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            time.sleep(0.5)
        raise AssertionError(f"not true within {timeout_s:g} s: {expression} (last: {value!r})")

    def screenshot_png(self) -> bytes:
        res = self.send("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        return base64.b64decode(res["data"])

    def close(self) -> None:
        try:
            if getattr(self, "_ws", None) is not None:
                self._ws.close()
        finally:
            if self.proc.poll() is None:
                self.proc.terminate()
                try:
                    self.proc.wait(20)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
            shutil.rmtree(self.profile, ignore_errors=True)


def pixels(png: bytes) -> np.ndarray:
    """The screenshot as an (h, w, 3) uint8 array."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
