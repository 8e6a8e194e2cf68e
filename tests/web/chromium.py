"""Debian's Chromium, headless, driven over the DevTools protocol on a pipe (--remote-debugging-pipe:
JSON messages separated by NUL bytes on file descriptors 3 and 4), so the tests need no WebSocket
library, no driver download and no network. WebGL2 runs on SwiftShader there (--disable-gpu)."""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# As root in a container: no sandbox; nothing fetched (QUIC, background networking, component updates,
# sync off); WebGL2 on SwiftShader with no GPU (--disable-gpu; Chromium is gating software WebGL behind
# --enable-unsafe-swiftshader, which 156 does not yet require); device pixels = CSS pixels.
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader", "--disable-extensions", "--mute-audio", "--hide-scrollbars",
         "--force-device-scale-factor=1")


class BrowserError(RuntimeError):
    pass


class Browser:
    """One Chromium process; pages are its targets. Call close() (or use `with`)."""

    def __init__(self, timeout: float = 60.0):
        if CHROMIUM is None:
            raise BrowserError("chromium is not installed")
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="d3d9gl-chromium-")
        to_chrome, self._out = os.pipe()
        self._in, from_chrome = os.pipe()

        def fds():
            os.dup2(to_chrome, 3)
            os.dup2(from_chrome, 4)
        self.proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={self.profile}", "--remote-debugging-pipe",
                                      "about:blank"], pass_fds=(3, 4), preexec_fn=fds,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome)
        os.close(from_chrome)
        self._buf, self._id, self.events = b"", 0, []

    def call(self, method: str, session: str = None, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._out, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            while b"\0" not in self._buf:
                if time.monotonic() > deadline:
                    raise BrowserError(f"{method}: no answer in {self.timeout} s")
                chunk = os.read(self._in, 1 << 20)
                if not chunk:
                    raise BrowserError(f"{method}: chromium closed the pipe")
                self._buf += chunk
            raw, _, self._buf = self._buf.partition(b"\0")
            m = json.loads(raw)
            if m.get("id") == self._id:
                if "error" in m:
                    raise BrowserError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def page(self, url: str, width: int = 800, height: int = 600, before: str = None,
             network: bool = False) -> "Page":
        """A new tab at `url`, loaded; `before`: a script run before the page's own; `network`: record
        its requests (Network.requestWillBeSent in self.events)."""
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        page = Page(self, target, session)
        self.call("Page.enable", session)
        self.call("Emulation.setDeviceMetricsOverride", session, width=width, height=height, deviceScaleFactor=1,
                  mobile=False)
        if before:
            self.call("Page.addScriptToEvaluateOnNewDocument", session, source=before)
        if network:
            self.call("Network.enable", session)
        self.call("Page.navigate", session, url=url)
        page.wait("document.readyState === 'complete'")
        return page

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for fd in (self._in, self._out):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Page:
    def __init__(self, browser: Browser, target: str, session: str):
        self.browser, self.target, self.session = browser, target, session

    def eval(self, expression: str):
        r = self.browser.call("Runtime.evaluate", self.session, expression=expression, returnByValue=True,
                              awaitPromise=True)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise BrowserError(f"{expression}: {d.get('exception', {}).get('description') or d.get('text')}")
        return r["result"].get("value")

    def wait(self, condition: str, timeout: float = 60.0):
        deadline = time.monotonic() + timeout
        while not self.eval(f"!!({condition})"):
            if time.monotonic() > deadline:
                raise BrowserError(f"waited {timeout} s for {condition}")
            time.sleep(0.05)

    def key(self, code: str, key: str, shift: bool = False) -> None:
        """A real key press (keydown, keyup) as the keyboard sends it: `code` like "KeyM", "Digit1"."""
        mods = 8 if shift else 0
        for kind in ("keyDown", "keyUp"):
            self.browser.call("Input.dispatchKeyEvent", self.session, type=kind, code=code, key=key, modifiers=mods)

    def mouse(self, kind: str, x: float, y: float, button: str = "left", **extra) -> None:
        self.browser.call("Input.dispatchMouseEvent", self.session, type=kind, x=x, y=y, button=button, **extra)

    def screenshot(self, width: int, height: int) -> bytes:
        r = self.browser.call("Page.captureScreenshot", self.session, format="png",
                              clip={"x": 0, "y": 0, "width": width, "height": height, "scale": 1})
        return base64.b64decode(r["data"])

    def close(self) -> None:
        self.browser.call("Target.closeTarget", targetId=self.target)
