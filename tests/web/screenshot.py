#!/usr/bin/env python3
"""A page in headless Chromium, its screenshot once it has settled.

    screenshot.py URL OUT.png [--chromium PATH] [--size 1400,900] [--timeout 120] [--settle 3]
                  [--then COMMAND --then-out OUT2.png]

Chromium runs headless with its software WebGL (SwiftShader) and is driven over its
DevTools protocol (a WebSocket; Python's standard library only). The page is taken once
Rerun's web viewer has started (its canvas is shown) and two screenshots `--settle` seconds
apart are the same: a recording opened at its end does not move. Prints, as JSON on stdout,
the seconds from the start of Chromium to the viewer's start and to the settled picture.
With --then, the shell COMMAND runs once the picture has settled (a change in what is
served), and the same page is taken again into OUT2.png once its picture has changed and
settled: what a browser that stays open sees of a live stream. Exits non-zero when the
viewer did not start, or a picture did not settle (or change) in time.
"""

import argparse
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request


class WebSocket:
    """The client side of a WebSocket (RFC 6455): text frames out, text frames in."""

    def __init__(self, url, timeout):
        assert url.startswith("ws://"), url
        host_port, path = url[len("ws://"):].split("/", 1)
        host, port = host_port.rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET /{path} HTTP/1.1\r\nHost: {host_port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("the DevTools socket closed during the handshake")
            head += chunk
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise ConnectionError(f"no WebSocket upgrade: {head[:200]!r}")

    def _read(self, n):
        buf = b""
        while len(buf) < n:
            chunk = self.sock.recv(n - len(buf))
            if not chunk:
                raise ConnectionError("the DevTools socket closed")
            buf += chunk
        return buf

    def send(self, text):
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        if n < 126:
            head = struct.pack("!BB", 0x81, 0x80 | n)
        elif n < 1 << 16:
            head = struct.pack("!BBH", 0x81, 0x80 | 126, n)
        else:
            head = struct.pack("!BBQ", 0x81, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
        self.sock.sendall(head + mask + masked)

    def recv(self):
        parts = []
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                (n,) = struct.unpack("!H", self._read(2))
            elif n == 127:
                (n,) = struct.unpack("!Q", self._read(8))
            payload = self._read(n)
            opcode = b0 & 0x0F
            if opcode == 0x8:
                raise ConnectionError("the DevTools socket was closed by Chromium")
            if opcode in (0x9, 0xA):  # ping, pong: not sent by Chromium's DevTools
                continue
            parts.append(payload)
            if b0 & 0x80:
                return b"".join(parts).decode()


class Page:
    """One page target of Chromium's DevTools protocol."""

    def __init__(self, ws):
        self.ws = ws
        self.next_id = 0

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return r.get("result", {}).get("value")

    def screenshot(self):
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    ap.add_argument("--size", default="1400,900")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds for the whole page")
    ap.add_argument("--settle", type=float, default=3.0, help="seconds between two equal screenshots")
    ap.add_argument("--then", help="a shell command to run once the first picture has settled")
    ap.add_argument("--then-out", help="the picture after --then, once it has changed and settled")
    a = ap.parse_args()

    profile = tempfile.mkdtemp(prefix="pfclab-chromium-")
    t0 = time.monotonic()
    browser = subprocess.Popen(
        [
            a.chromium,
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            f"--window-size={a.size}",
            "--remote-debugging-port=0",
            a.url,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = t0 + a.timeout
        # Chromium writes the port it chose into the profile
        active = os.path.join(profile, "DevToolsActivePort")
        while not (os.path.exists(active) and open(active).read().count("\n") >= 1):
            if time.monotonic() > deadline or browser.poll() is not None:
                sys.exit("Chromium did not start its DevTools server")
            time.sleep(0.1)
        port = int(open(active).read().split("\n")[0])
        page_ws = None
        while page_ws is None:
            targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10))
            page_ws = next((t["webSocketDebuggerUrl"] for t in targets if t.get("type") == "page"), None)
            if page_ws is None:
                if time.monotonic() > deadline:
                    sys.exit("Chromium opened no page")
                time.sleep(0.1)
        page = Page(WebSocket(page_ws, timeout=60))

        # the viewer has started once index.html shows its canvas
        started = None
        while started is None:
            shown = page.evaluate(
                "(() => { const c = document.getElementById('the_canvas_id');"
                " return !!c && !c.classList.contains('hidden'); })()"
            )
            if shown:
                started = time.monotonic() - t0
                break
            if time.monotonic() > deadline:
                page_text = page.evaluate("document.body ? document.body.innerText : ''")
                open(a.out, "wb").write(page.screenshot())
                sys.exit(f"the web viewer did not start within {a.timeout:.0f} s; the page says: {page_text!r}")
            time.sleep(0.25)

        # then the picture: two equal screenshots in a row
        last = page.screenshot()
        while True:
            time.sleep(a.settle)
            shot = page.screenshot()
            if shot == last:
                break
            last = shot
            if time.monotonic() > deadline:
                open(a.out, "wb").write(shot)
                sys.exit(f"the picture did not settle within {a.timeout:.0f} s")
        settled = time.monotonic() - t0 - a.settle
        open(a.out, "wb").write(shot)
        times = {"viewer_started_s": round(started, 1), "picture_settled_s": round(settled, 1)}
        if a.then:
            first = shot
            t1 = time.monotonic()
            subprocess.run(a.then, shell=True, check=True)
            deadline = t1 + a.timeout
            last = first
            while True:
                time.sleep(a.settle)
                shot = page.screenshot()
                if shot != first and shot == last:
                    break
                last = shot
                if time.monotonic() > deadline:
                    open(a.then_out, "wb").write(shot)
                    sys.exit(f"the picture did not change and settle within {a.timeout:.0f} s of --then")
            open(a.then_out, "wb").write(shot)
            times["changed_and_settled_after_then_s"] = round(time.monotonic() - t1 - a.settle, 1)
        print(json.dumps(times))
    finally:
        browser.terminate()
        try:
            browser.wait(timeout=10)
        except subprocess.TimeoutExpired:
            browser.kill()
            browser.wait()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    main()
