"""Reports: every claimed design is in the database, every referenced image exists, and the
HTML loads in a real headless browser offline: no console errors, no broken images, no
network requests, a screenshot is produced.

The browser is Debian's chromium driven over the DevTools protocol on a pipe
(--remote-debugging-pipe: NUL-terminated JSON on fds 3 and 4, stdlib only).
Without chromium the browser test is skipped, unless CI is set (then it fails).
"""

from __future__ import annotations

import base64
import json
import os
import queue
import re
import shutil
import sqlite3
import subprocess
import threading
import time
from pathlib import Path

import pytest

from mehpp_cad.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "designs" / "sweeps" / "example.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "example"
    assert main(["sweep", str(EXAMPLE), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def design_dir(tmp_path_factory):
    from mehpp_cad.cad.build import build, write_build
    from mehpp_cad.design import load_design
    from mehpp_cad.report.design_report import write_design_report
    from mehpp_cad.screen import screen

    out = tmp_path_factory.mktemp("design")
    design = load_design(ROOT / "designs" / "baseline.toml")
    write_build(build(design), out)
    write_design_report(out, screen(design, hifi=True), out / "manifest.json")
    return out


def db_rows(out: Path) -> dict[int, dict]:
    con = sqlite3.connect(out / "results.sqlite")
    con.row_factory = sqlite3.Row
    try:
        return {r["idx"]: dict(r) for r in con.execute("SELECT * FROM results")}
    finally:
        con.close()


def md_tables(md: str) -> list[list[list[str]]]:
    tables, cur = [], []
    for line in md.splitlines():
        if line.startswith("|"):
            cur.append([c.strip() for c in line.strip("|").split(" | ")])
        elif cur:
            tables.append(cur)
            cur = []
    if cur:
        tables.append(cur)
    return tables


def check_images(out: Path) -> int:
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    names = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert names
    for name in names:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) if name.endswith(".png") else b"<svg" in data
    uris = re.findall(r'<img src="data:image/png;base64,([^"]+)"', html)
    assert len(uris) == len([n for n in names if n.endswith(".png")])
    for u in uris:
        assert base64.b64decode(u).startswith(PNG_MAGIC)
    # self-contained: no external resources referenced
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "<link" not in html
    return len(names)


def test_sweep_report_claims_only_designs_in_the_database(sweep_dir):
    from mehpp_cad.report.sweep_report import rank_by_margin, rank_by_pressure

    rows = db_rows(sweep_dir)
    md = (sweep_dir / "report.md").read_text()
    tables = md_tables(md)
    counts = dict(zip(tables[0][0], tables[0][2]))
    assert int(counts["in the database"]) == len(rows)
    assert int(counts["valid designs"]) == sum(r["error"] is None for r in rows.values())
    ranked = [t for t in tables if t[0][:3] == ["rank", "point", "design hash"]]
    assert len(ranked) == 2
    expect = [rank_by_margin(list(rows.values()), 8), rank_by_pressure(list(rows.values()), 8)]
    for table, want in zip(ranked, expect):
        body = table[2:]
        assert body, "the report lists designs"
        for line, row in zip(body, want):
            idx, h12 = int(line[1]), line[2]
            assert rows[idx]["hash"][:12] == h12
            # the margin table is the paper's criterion; the pressure table is of designs that pump
            assert rows[idx]["passes"] == 1 if want is expect[0] else rows[idx]["sequence.peristaltic"] == 1
            assert idx == row["idx"]
        assert len(body) == len(want)
    margins = [rows[int(line[1])]["margin"] for line in ranked[0][2:]]
    assert margins == sorted(margins, reverse=True)
    assert check_images(sweep_dir) >= 4
    # the section model's domains: the count of pumping designs in each, from the database
    from collections import Counter

    pumps = Counter(r["section.error_bar.domain"] for r in rows.values()
                    if r["error"] is None and r["sequence.peristaltic"] == 1)
    line = [x for x in md.splitlines() if x.startswith("Section model: the frame")]
    assert len(line) == 1 and f"of the {sum(pumps.values())} designs that pump" in line[0]
    assert f"{pumps.get('beam', 0)} whose wall beside the magnet is at least 2.5" in line[0]
    assert f"{pumps.get('short_wall', 0)} whose wall beside the magnet is under 2.5" in line[0]


def test_report_command_rewrites_and_refuses_non_sweeps(sweep_dir, tmp_path, capsys):
    before = (sweep_dir / "report.md").read_text()
    assert main(["report", str(sweep_dir)]) == 0
    assert (sweep_dir / "report.md").read_text() == before   # deterministic
    assert main(["report", str(tmp_path)]) == 2
    assert "results.sqlite" in capsys.readouterr().err
    assert not (tmp_path / "report.html").exists()


def test_design_report_embeds_previews_viewer_and_manifest(design_dir):
    html = (design_dir / "report.html").read_text()
    manifest = json.loads((design_dir / "manifest.json").read_text())
    svgs = [n for n, f in manifest["files"].items() if f["kind"] == "svg"]
    assert svgs and html.count("<svg") >= len(svgs)
    assert '<iframe title="assembly"' in html and "THREE" in html   # three.js inlined
    for part in manifest["parts"]:
        assert f"<td class=\"t\">{part}</td>" in html
    check_images(design_dir)


# --------------------------------------------------------------------------- the browser

def find_chromium() -> str:
    path = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
    if path is None:
        msg = "chromium is not installed (apt-get install -y chromium)"
        if os.environ.get("CI"):
            pytest.fail(msg + " but CI is set: the browser test must run")
        pytest.skip(msg)
    return path


class DevTools:
    """Chromium's DevTools protocol over --remote-debugging-pipe."""

    def __init__(self, exe: str, profile: Path):
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()

        def fds():
            os.dup2(to_r, 3)
            os.dup2(from_w, 4)

        self.proc = subprocess.Popen(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
             "--disable-quic", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--disable-extensions",
             f"--user-data-dir={profile}", "--remote-debugging-pipe", "about:blank"],
            pass_fds=(3, 4), preexec_fn=fds, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_r)
        os.close(from_w)
        self._id = 0
        self.events: list[dict] = []
        self._replies: dict[int, dict] = {}
        self._q: "queue.Queue[dict]" = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        buf = b""
        while True:
            chunk = os.read(self._from_r, 1 << 16)
            if not chunk:
                return
            buf += chunk
            while b"\0" in buf:
                msg, buf = buf.split(b"\0", 1)
                self._q.put(json.loads(msg))

    def _pump(self, timeout: float) -> None:
        try:
            msg = self._q.get(timeout=timeout)
        except queue.Empty:
            return
        if "id" in msg:
            self._replies[msg["id"]] = msg
        else:
            self.events.append(msg)
            if msg.get("method") == "Target.attachedToTarget":   # an iframe in its own process
                sid = msg["params"]["sessionId"]
                for m in ("Runtime.enable", "Log.enable", "Network.enable",
                          "Runtime.runIfWaitingForDebugger"):
                    self.send(m, session=sid)

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        return self._id

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 30) -> dict:
        i = self.send(method, params, session)
        end = time.monotonic() + timeout
        while i not in self._replies:
            if time.monotonic() > end:
                raise TimeoutError(method)
            self._pump(0.1)
        reply = self._replies.pop(i)
        assert "error" not in reply, reply
        return reply.get("result", {})

    def wait_event(self, method: str, timeout: float = 30) -> None:
        end = time.monotonic() + timeout
        while not any(e.get("method") == method for e in self.events):
            if time.monotonic() > end:
                raise TimeoutError(method)
            self._pump(0.1)

    def idle(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._pump(0.05)

    def close(self) -> None:
        try:
            self.send("Browser.close")
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_w)


def load_in_browser(page: Path, profile: Path, shot: Path) -> dict:
    """Load a page; return its console errors, failed/remote requests and image states."""
    dt = DevTools(find_chromium(), profile)
    try:
        target = dt.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = dt.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for m in ("Page.enable", "Runtime.enable", "Log.enable", "Network.enable"):
            dt.call(m, session=sid)
        dt.call("Target.setAutoAttach", {"autoAttach": True, "waitForDebuggerOnStart": False,
                                         "flatten": True}, session=sid)
        dt.call("Emulation.setDeviceMetricsOverride", {"width": 1280, "height": 2200,
                                                       "deviceScaleFactor": 1, "mobile": False},
                session=sid)
        dt.call("Page.navigate", {"url": page.resolve().as_uri()}, session=sid)
        dt.wait_event("Page.loadEventFired", timeout=60)
        dt.idle(3.0)   # the 3-D viewer decodes its model and renders
        images = json.loads(dt.call("Runtime.evaluate", {
            "expression": "JSON.stringify(Array.from(document.images).map("
                          "i => [i.complete, i.naturalWidth, i.dataset.name || i.src.slice(0, 40)]))",
            "returnByValue": True}, session=sid)["result"]["value"])
        png = base64.b64decode(dt.call("Page.captureScreenshot", {"format": "png"}, session=sid)["data"])
        shot.write_bytes(png)
    finally:
        dt.close()
    ev = dt.events
    errors = [e["params"] for e in ev if e.get("method") == "Runtime.exceptionThrown"]
    errors += [e["params"] for e in ev if e.get("method") == "Runtime.consoleAPICalled"
               and e["params"]["type"] in ("error", "assert")]
    errors += [e["params"]["entry"] for e in ev if e.get("method") == "Log.entryAdded"
               and e["params"]["entry"]["level"] == "error"]
    requests = [e["params"]["request"]["url"] for e in ev if e.get("method") == "Network.requestWillBeSent"]
    failed = [e["params"] for e in ev if e.get("method") == "Network.loadingFailed"]
    return {"errors": errors, "remote": [u for u in requests if not u.startswith(("file:", "data:", "about:", "blob:"))],
            "failed": failed, "images": images, "requests": requests}


@pytest.mark.parametrize("which", ["sweep", "design"])
def test_reports_load_offline_in_headless_chromium(which, sweep_dir, design_dir, tmp_path):
    find_chromium()
    out = sweep_dir if which == "sweep" else design_dir
    shot = out / f"screenshot_{which}.png"
    got = load_in_browser(out / "report.html", tmp_path / "profile", shot)
    assert got["errors"] == [], got["errors"]
    assert got["remote"] == [], got["remote"]
    assert got["failed"] == [], got["failed"]
    assert got["images"] and all(ok and width > 0 for ok, width, _ in got["images"]), got["images"]
    assert any(u.startswith("file:") for u in got["requests"])   # the page itself was seen
    data = shot.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000


def test_design_report_without_a_build(tmp_path):
    from mehpp_cad.design import load_design
    from mehpp_cad.report.design_report import write_design_report
    from mehpp_cad.screen import screen

    paths = write_design_report(tmp_path, screen(load_design(ROOT / "designs" / "baseline.toml")), None)
    assert {p.name for p in paths} == {"cross_section.png", "design_screen.png", "report.md", "report.html"}
    check_images(tmp_path)
