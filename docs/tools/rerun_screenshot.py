"""Screenshot of a run in rerun's web viewer, for ``docs/`` (needs Chromium; not run in CI).

    MUJOCO_GL=egl python docs/tools/rerun_screenshot.py [--scenario hill-climb]
        [--duration-s 4] [--wait-s 180] [--out docs/rerun_view.png]

Runs the scenario, records it (:func:`scenarios.recording.record_run`), serves the file with
``rerun --serve-web`` on local ports, opens the viewer in headless Chromium (software WebGL,
SwiftShader) and saves a PNG through the DevTools protocol (``websockets``) after ``--wait-s``.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))  # the checkout's scenarios, not an installed copy

from scenarios.library import load  # noqa: E402
from scenarios.params import apply_params  # noqa: E402
from scenarios.recording import record_run  # noqa: E402
from scenarios.runner import run_scenario  # noqa: E402

BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_http(url: str, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while True:
        try:
            urllib.request.urlopen(url, timeout=2).close()
            return
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


def _cdp_screenshot(exe: str, url: str, out: Path, size: tuple[int, int], wait_s: float) -> None:
    """Open ``url`` in headless Chromium, wait ``wait_s`` seconds (real time: the viewer's
    WebAssembly loads and its software renderer draws), and save a PNG through the DevTools
    protocol (Chromium's own ``--screenshot`` fires before the viewer has drawn)."""
    from websockets.sync.client import connect

    port = _free_port()
    with tempfile.TemporaryDirectory() as profile:
        browser = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--hide-scrollbars", f"--user-data-dir={profile}",
             f"--window-size={size[0]},{size[1]}", f"--remote-debugging-port={port}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
        try:
            _wait_http(f"http://127.0.0.1:{port}/json/version", 30.0)
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
                page = next(t for t in json.load(r) if t["type"] == "page")
            with connect(page["webSocketDebuggerUrl"], max_size=None) as ws:
                def call(n: int, method: str, **params) -> dict:
                    ws.send(json.dumps({"id": n, "method": method, "params": params}))
                    while True:
                        msg = json.loads(ws.recv(timeout=120.0))
                        if msg.get("id") == n:
                            return msg.get("result", {})

                call(1, "Page.navigate", url=url)
                time.sleep(wait_s)
                shot = call(2, "Page.captureScreenshot", format="png")
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(base64.b64decode(shot["data"]))
        finally:
            os.killpg(browser.pid, signal.SIGTERM)
            browser.wait(timeout=10)


def screenshot(rrd: Path, out: Path, *, size: tuple[int, int] = (1920, 1080),
               wait_s: float = 180.0, browser: str | None = None) -> None:
    """Serve ``rrd`` with ``rerun --serve-web`` and save Chromium's view of it to ``out``.

    Args:
        rrd: the recording.
        out: the PNG to write.
        size: window size, px.
        wait_s: time given to the viewer to load and draw before the shot, s.
        browser: the Chromium executable (default: the first of :data:`BROWSERS` on PATH).
    """
    exe = browser or next((b for b in map(shutil.which, BROWSERS) if b), None)
    if exe is None:
        raise SystemExit("no Chromium on PATH (Debian: apt-get install chromium)")
    rerun = Path(sys.executable).with_name("rerun")
    web, grpc = _free_port(), _free_port()
    server = subprocess.Popen([str(rerun) if rerun.exists() else "rerun", "--serve-web",
                               "--bind", "127.0.0.1", "--web-viewer-port", str(web),
                               "--port", str(grpc), str(rrd)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)  # the venv's `rerun` wraps a child
    try:
        _wait_http(f"http://127.0.0.1:{web}/", 30.0)
        source = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
        _cdp_screenshot(exe, f"http://127.0.0.1:{web}/?url={source}", out, size, wait_s)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="hill-climb")
    ap.add_argument("--duration-s", default="4")
    ap.add_argument("--out", type=Path, default=Path("docs/rerun_view.png"))
    ap.add_argument("--size", default="1920x1080", help="window size, px (WIDTHxHEIGHT)")
    ap.add_argument("--wait-s", type=float, default=180.0, help="load time before the shot, s")
    ap.add_argument("--browser", default=None)
    a = ap.parse_args()
    s, v = apply_params(load(a.scenario), [("duration_s", a.duration_s)])
    result = run_scenario(s, v, body_every=10)
    w, h = (int(x) for x in a.size.split("x"))
    with tempfile.TemporaryDirectory() as d:
        rrd = Path(d) / "run.rrd"
        record_run(result, rrd)
        screenshot(rrd, a.out, size=(w, h), wait_s=a.wait_s, browser=a.browser)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
