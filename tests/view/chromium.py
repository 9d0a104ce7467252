# SPDX-License-Identifier: MIT
"""Headless Chromium driven through the DevTools protocol over its own pipe.

`chromium --remote-debugging-pipe` reads protocol commands from file descriptor 3 and writes
replies and events to descriptor 4, each message JSON ended by a NUL byte (Chrome DevTools
Protocol, "--remote-debugging-pipe"), so no WebSocket client is needed. One page target is
attached in flat mode; commands to it carry the id the attachment returns (sessionId).
"""
import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import time

# As root in a container: no sandbox; no network but the page's own; WebGL on SwiftShader
# (the CPU), since there is no GPU.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--hide-scrollbars", "--mute-audio", "--remote-debugging-pipe"]


def find() -> "str | None":
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Chromium:
    def __init__(self, profile_dir, log, width=1280, height=760, timeout_s=60.0):
        """profile_dir: a new empty directory; log: where chromium's stderr goes."""
        self.timeout_s = timeout_s
        self.log = log
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def arrange_fds():
            # The protocol's descriptors are 3 (commands in) and 4 (replies out): first move
            # both ends out of the way, then onto 3 and 4.
            r = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10)
            w = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)
            os.dup2(r, 3)
            os.dup2(w, 4)

        with open(log, "wb") as err:
            self.proc = subprocess.Popen(
                [find(), *FLAGS, f"--user-data-dir={profile_dir}",
                 f"--window-size={width},{height}", "about:blank"],
                stdin=subprocess.DEVNULL, stdout=err, stderr=err, preexec_fn=arrange_fds,
                close_fds=False)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next_id = 0
        self._buffer = b""
        self.page_id = None
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.page_id = self.call("Target.attachToTarget", targetId=target,
                                 flatten=True)["sessionId"]
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def _message(self, deadline):
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited ({self.proc.returncode}), log: {self.log}")
            if left <= 0:
                raise RuntimeError(f"chromium did not answer in {self.timeout_s:g} s")
            ready, _, _ = select.select([self._from_chrome], [], [], left)
            if ready:
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed its protocol pipe")
                self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method, **params):
        """Send one command (to the page once attached) and return its result."""
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params}
        if self.page_id is not None and not method.startswith("Target."):
            msg["sessionId"] = self.page_id
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout_s
        while True:
            reply = self._message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def goto(self, url):
        self.call("Page.navigate", url=url)

    def evaluate(self, expression):
        """The JSON value of a JavaScript expression in the page."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", format="png")["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))

    def close(self):
        try:
            self.call("Browser.close")
        except (RuntimeError, OSError):
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_chrome)
        os.close(self._from_chrome)
