"""The dataset report page: written for a tiny rendered dataset, then opened in headless Chromium.

Chromium is driven through its DevTools protocol over ``--remote-debugging-pipe`` (JSON
messages separated by NUL bytes on file descriptors 3 and 4), so no Python package and no
ChromeDriver is needed — only Debian's ``chromium`` (the Makefile's test target installs it).
"""

from __future__ import annotations

import base64
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from generator.dataset import reader as dataset
from generator.pipeline import render_dataset
from generator.report.page import write_report

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


# --------------------------------------------------------------------------------------------
# A minimal DevTools-protocol client over a pipe


def _above_4(fd: int) -> int:
    """The same pipe end on a descriptor >= 10, so that moving it to 3 or 4 cannot clobber the other."""
    import fcntl

    high = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
    os.close(fd)
    return high


class Chromium:
    """Headless Chromium with the DevTools protocol on fds 3 (commands in) and 4 (replies out)."""

    def __init__(self, binary: str, profile: Path, width: int = 1400, height: int = 1000):
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        cmd_r, out_w = (_above_4(fd) for fd in (cmd_r, out_w))
        flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio", f"--window-size={width},{height}",
                 f"--user-data-dir={profile}", "--remote-debugging-pipe", "about:blank"]
        # a tiny launcher puts the pipe ends on the descriptors Chromium expects, then execs it
        launcher = "import os, sys; os.dup2(int(sys.argv[1]), 3); os.dup2(int(sys.argv[2]), 4); " \
                   "os.close(int(sys.argv[1])); os.close(int(sys.argv[2])); os.execv(sys.argv[3], sys.argv[3:])"
        self.proc = subprocess.Popen([sys.executable, "-c", launcher, str(cmd_r), str(out_w), binary, *flags],
                                     pass_fds=(cmd_r, out_w), stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        os.close(cmd_r)
        os.close(out_w)
        self._next_id = 0
        self._messages: queue.Queue = queue.Queue()
        self.events: list[dict] = []
        self._replies: dict[int, dict] = {}
        threading.Thread(target=self._read, daemon=True).start()
        self._stderr: list[bytes] = []
        threading.Thread(target=lambda: self._stderr.extend(self.proc.stderr), daemon=True).start()
        self.session = None

    def _read(self) -> None:
        buf = b""
        while True:
            try:
                chunk = os.read(self._out_r, 1 << 16)
            except OSError:
                break
            if not chunk:
                break
            buf += chunk
            *done, buf = buf.split(b"\0")
            for raw in done:
                self._messages.put(json.loads(raw))
        self._messages.put(None)

    def _pump(self, timeout: float) -> dict | None:
        msg = self._messages.get(timeout=timeout)
        if msg is None:
            err = b"".join(self._stderr)[-2000:].decode("utf-8", "replace")
            raise RuntimeError(f"Chromium closed the DevTools pipe: {err}")
        if "id" in msg:
            self._replies[msg["id"]] = msg
        else:
            self.events.append(msg)
        return msg

    def send(self, method: str, params: dict | None = None, session: bool = True, timeout: float = 30.0) -> dict:
        self._next_id += 1
        mid = self._next_id
        msg = {"id": mid, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while mid not in self._replies:
            self._pump(max(0.01, deadline - time.monotonic()))
        reply = self._replies.pop(mid)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply["result"]

    def wait_event(self, method: str, timeout: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout
        seen = 0
        while True:
            for e in self.events[seen:]:
                if e.get("method") == method:
                    return e
            seen = len(self.events)
            self._pump(max(0.01, deadline - time.monotonic()))

    def open(self, url: str) -> None:
        """A new tab attached in flat mode, console and log collected, ``url`` loaded."""
        target = self.send("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self.session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True},
                                 session=False)["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.send(f"{domain}.enable")
        self.events.clear()
        self.send("Page.navigate", {"url": url})
        self.wait_event("Page.loadEventFired", timeout=60)

    def evaluate(self, expression: str):
        result = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def errors(self) -> list[str]:
        """Console errors, uncaught exceptions and failed loads the page reported."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console: " + " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
            elif m == "Runtime.exceptionThrown":
                out.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:500])
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                entry = p["entry"]
                out.append(f"log ({entry.get('source')}): {entry.get('text')} {entry.get('url', '')}")
        return out

    def screenshot(self, path: Path, max_height: int = 16000) -> tuple[int, int]:
        """The whole page (up to ``max_height`` CSS px) as PNG; returns its size."""
        size = self.send("Page.getLayoutMetrics")["cssContentSize"]
        w, h = int(size["width"]), min(int(size["height"]), max_height)
        data = self.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True,
                                                    "clip": {"x": 0, "y": 0, "width": w, "height": h, "scale": 1}},
                         timeout=60)["data"]
        path.write_bytes(base64.b64decode(data))
        return w, h

    def close(self) -> None:
        try:
            self.send("Browser.close", session=False, timeout=5)
        except Exception:  # noqa: BLE001 - it may be gone already
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_w)
        os.close(self._out_r)


PAGE_STATE = """JSON.stringify({
  images: Array.from(document.images).map(i => ({src: i.getAttribute('src'), complete: i.complete,
                                                  w: i.naturalWidth, h: i.naturalHeight})),
  text: document.body.innerText,
  ids: Array.from(document.querySelectorAll('[id]')).map(e => e.id),
  scripts: document.scripts.length,
  external: Array.from(document.querySelectorAll('[src],[href]'))
            .map(e => e.getAttribute('src') || e.getAttribute('href'))
            .filter(u => /^[a-z][a-z0-9+.-]*:/i.test(u) || u.startsWith('/')),
})"""


def open_page(binary: str, html: Path, tmp: Path, screenshot: Path | None = None) -> tuple[dict, list[str]]:
    browser = Chromium(binary, tmp / "chromium-profile")
    try:
        browser.open(html.resolve().as_uri())
        state = json.loads(browser.evaluate(PAGE_STATE))
        if screenshot is not None:
            state["screenshot_size"] = browser.screenshot(screenshot)
        time.sleep(0.2)  # late console messages
        browser.send("Runtime.evaluate", {"expression": "1"})
        return state, browser.errors()
    finally:
        browser.close()


# --------------------------------------------------------------------------------------------
# The dataset


def _scene() -> dict:
    small = {"width": 96, "height": 72, "fx": 126.0, "fy": 126.0, "cx": 47.5, "cy": 35.5}
    return {
        "name": "report-tiny",
        "description": "a dome and a block under a speckle projector, for the report test",
        "objects": [{"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [1.2, 1.2]},
                    {"id": "dome", "shape": "sphere", "center": [0.04, 0.03, 0.07], "radius": 0.07},
                    {"id": "block", "shape": "box", "center": [-0.12, -0.02, 0.04], "size": [0.08, 0.1, 0.08],
                     "rotation": [0, 0, 30]}],
        "lights": [{"id": "key", "type": "point", "position": [0.5, -0.7, 1.4], "intensity": 6.0},
                   {"id": "room", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "speckle_jennings", "brightness": 2.0,
                        "intrinsics": {"width": 128, "height": 96, "fx": 150.0, "fy": 150.0, "cx": 63.5, "cy": 47.5},
                        "pose": {"position": [0.25, -0.85, 0.95], "look_at": [0, 0, 0.03]}}],
        "acquisition": [
            {"id": "robot", "type": "stations", "intrinsics": small, "pairs": True,
             "poses": [{"position": [-0.3, -0.85, 0.7], "look_at": [0, 0, 0.04]},
                       {"position": [0.3, -0.85, 0.7], "look_at": [0, 0, 0.04]}],
             "shots": [{"id": "texture", "projector": "lcd", "lights": ["room"]},
                       {"id": "lit", "lights": ["key", "room"]}]},
            {"id": "narrow", "type": "triplet", "baselines": [0.1, 0.1], "intrinsics": small,
             "center": {"position": [0.0, -0.9, 0.75], "look_at": [0, 0, 0.04]},
             "shots": [{"id": "texture", "projector": "lcd", "lights": ["room"]}]},
            {"id": "photometric", "type": "photometric", "intrinsics": small,
             "pose": {"position": [0.0, -0.9, 0.75], "look_at": [0, 0, 0.04]}, "lights": ["key"]},
        ],
        "render": {"spp": 4, "max_depth": 2, "seed": 0},
    }


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, mitsuba):
    tmp = tmp_path_factory.mktemp("report")
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene(), sort_keys=False))
    root = render_dataset(path, tmp / "ds")
    t0 = time.perf_counter()
    index = write_report(root)
    first = time.perf_counter() - t0
    return dataset.load(root), index, first


@pytest.fixture(scope="module")
def chromium():
    binary = _chromium()
    if binary is None:
        pytest.skip("no Chromium binary (chromium, chromium-browser or google-chrome) on PATH: "
                    "install Debian's chromium package (`apt-get install -y chromium`; `make test` does)")
    return binary


# --------------------------------------------------------------------------------------------
# Tests


def test_page_lists_every_shot_and_camera(tiny):
    ds, index, _ = tiny
    assert index == ds.root / "report" / "index.html"
    page = index.read_text(encoding="utf-8")
    for s in ds.shots:
        assert f'id="shot-{s.id}"' in page and f"thumbs/{s.id}.png" in page
    for cid in ds.manifest.cameras:
        assert f'id="cam-{cid}"' in page
    for table in ("tables/robot_pairs.csv", "photometric/photometric.json"):
        assert table in page
    # only images under report/, relative links, no scripts
    assert "<script" not in page and "http://" not in page and "https://" not in page


def test_report_is_cached_and_rebuilds_what_changed(tiny):
    ds, index, first = tiny
    report = index.parent
    before = {p: p.stat().st_mtime_ns for p in report.rglob("*.png")}
    t0 = time.perf_counter()
    write_report(ds.root)
    again = time.perf_counter() - t0
    after = {p: p.stat().st_mtime_ns for p in report.rglob("*.png")}
    assert before == after  # nothing rebuilt
    print(f"report: first {first:.2f} s, cached {again:.3f} s, {len(before)} images")  # noqa: T201
    thumb = report / "thumbs" / f"{ds.shots[0].id}.png"
    thumb.unlink()
    write_report(ds.root)
    assert thumb.exists()
    changed = {p for p in report.rglob("*.png") if after.get(p) != p.stat().st_mtime_ns}
    assert changed == {thumb}


def test_thumbnails_and_truth_maps(tiny):
    ds, index, _ = tiny
    from generator import io

    report = index.parent
    shot = ds.shots[0]
    thumb = io.read_png(report / "thumbs" / f"{shot.id}.png")
    assert thumb.dtype.name == "uint8" and thumb.shape == (72, 96, 3)
    full = ds.image(shot.id, "png")
    assert abs(float(thumb.mean()) - float(full.mean()) / 257) < 1.0
    cam = shot.camera
    depth = io.read_png(report / "truth" / cam / "depth.png")
    mask = ds.truth(cam, "mask") > 0
    assert depth.shape == (72, 96, 3)
    assert (depth[~mask] == (150, 150, 150)).all()  # background grey, surfaces colour-mapped
    normals = io.read_png(report / "truth" / cam / "normal_camera.png")
    n = ds.truth(cam, "normal_camera")
    assert abs(int(normals[36, 48, 2]) - round((n[36, 48, 2] + 1) / 2 * 255)) <= 1
    rect = ds.manifest.pairs["narrow_lc"].cam0
    assert (report / "truth" / rect / "disparity.png").exists()
    page = index.read_text(encoding="utf-8")
    assert "scale_plasma.png" in page and "disparity [px]" in page and "depth (camera z) [m]" in page


def test_chromium_harness_sees_errors(chromium, tmp_path):
    """The check itself: a broken image and a console error are reported."""
    page = tmp_path / "broken.html"
    page.write_text('<!DOCTYPE html><html><body><img src="missing.png"><script>console.error("boom")</script>'
                    "</body></html>")
    state, errors = open_page(chromium, page, tmp_path)
    assert state["images"][0]["w"] == 0
    assert any("boom" in e for e in errors)
    assert any("missing.png" in e or "ERR_FILE_NOT_FOUND" in e for e in errors)


def test_report_renders_in_chromium(tiny, chromium, tmp_path):
    ds, index, _ = tiny
    shot_png = tmp_path / "report.png"
    state, errors = open_page(chromium, index, tmp_path, screenshot=shot_png)
    assert errors == []
    assert state["scripts"] == 0 and state["external"] == []
    images = state["images"]
    n_expected = len(ds.shots) + 1  # every thumbnail and the network plot, at least
    assert len(images) >= n_expected
    bad = [i for i in images if not (i["complete"] and i["w"] > 0)]
    assert bad == []
    assert all(not i["src"].startswith("..") for i in images)  # only images under report/
    text = state["text"]
    for s in ds.shots:
        assert s.id in text
    for cid in ds.manifest.cameras:
        assert cid in text
    assert shot_png.stat().st_size > 10_000
    w, h = state["screenshot_size"]
    print(f"screenshot {shot_png} ({w}×{h} CSS px), {len(images)} images")  # noqa: T201


def test_report_command(tiny, tmp_path, capsys):
    import argparse

    from generator.cli import report as report_cli
    from generator.errors import UserError

    parser = argparse.ArgumentParser(prog="plasterbench")
    report_cli.add_parser(parser.add_subparsers(dest="command"))
    ds, index, _ = tiny
    assert report_cli.run(parser.parse_args(["report", str(ds.root)])) == 0
    assert str(index) in capsys.readouterr().out
    with pytest.raises(UserError, match="no manifest.json"):
        report_cli.run(parser.parse_args(["report", str(tmp_path)]))
