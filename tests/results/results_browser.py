"""A headless Chromium driven over the DevTools protocol (tornado's websocket client, already a
dependency of Dask distributed): open a page from disk, collect console and log errors, evaluate a
script in the rendered page, take a screenshot."""
from __future__ import annotations

import asyncio
import base64
import json
import shutil
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Self

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run", "--remote-debugging-port=0"]
START_TIMEOUT_S = 60.0


def chromium() -> str | None:
    """The Chromium executable (Debian package ``chromium``), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class PageSession:
    """One browser with a fresh profile in ``profile``; :meth:`open` runs one page visit."""

    def __init__(self, profile: Path, width: int = 1280, height: int = 900) -> None:
        self.profile, self.width, self.height = profile, width, height

    def __enter__(self) -> Self:
        self.proc = subprocess.Popen([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={self.profile}",
                                      f"--window-size={self.width},{self.height}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = self.profile / "DevToolsActivePort"
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (port_file.is_file() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read())
        self.ws_url = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")
        return self

    def __exit__(self, *exc) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def open(self, page: Path, expression: str, screenshot: Path | None = None) -> dict:
        """Load ``page``, evaluate ``expression`` (its JSON-able value is returned as ``value``), and
        return with it the ``errors`` (console errors, exceptions, error log entries)."""
        return asyncio.run(self._visit(page, expression, screenshot))

    async def _visit(self, page: Path, expression: str, screenshot: Path | None) -> dict:
        from tornado.websocket import websocket_connect

        ws = await websocket_connect(self.ws_url, max_message_size=256 * 1024 * 1024)
        counter, errors, loaded = iter(range(1, 10**6)), [], asyncio.Event()
        replies: dict[int, asyncio.Future] = {}

        async def reader() -> None:
            while (msg := await ws.read_message()) is not None:
                m = json.loads(msg)
                if "id" in m and m["id"] in replies:
                    replies.pop(m["id"]).set_result(m)
                elif m.get("method") == "Page.loadEventFired":
                    loaded.set()
                elif m.get("method") == "Runtime.exceptionThrown":
                    errors.append(m["params"]["exceptionDetails"].get("text", "exception"))
                elif m.get("method") == "Runtime.consoleAPICalled" and m["params"]["type"] in ("error", "assert"):
                    errors.append(str(m["params"]["args"]))
                elif m.get("method") == "Log.entryAdded" and m["params"]["entry"]["level"] == "error":
                    errors.append(m["params"]["entry"]["text"])

        async def call(method: str, **params) -> dict:
            i = next(counter)
            reply_future = replies[i] = asyncio.get_running_loop().create_future()
            await ws.write_message(json.dumps({"id": i, "method": method, "params": params}))
            reply = await asyncio.wait_for(reply_future, 60)
            if "error" in reply:
                raise RuntimeError(f"{method}: {reply['error']}")
            return reply["result"]

        task = asyncio.create_task(reader())
        for domain in ("Page", "Runtime", "Log"):
            await call(f"{domain}.enable")
        await call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height, deviceScaleFactor=1,
                   mobile=False)
        await call("Page.navigate", url=page.resolve().as_uri())
        await asyncio.wait_for(loaded.wait(), 60)
        await asyncio.sleep(0.3)   # late console / log entries
        result = await call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if screenshot is not None:
            shot = await call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
            screenshot.write_bytes(base64.b64decode(shot["data"]))
        ws.close()
        task.cancel()
        return {"value": result["result"].get("value"), "errors": errors,
                "exception": result.get("exceptionDetails")}
