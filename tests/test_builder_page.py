"""Issue 13, part 3: the design report is a page a builder can work from.

The baseline's export (`mehpp run`, from a directory without designs/) holds
a report whose builder's page has the dimensioned sections, the parts list,
the print guidance, the assembly steps and the controller levels of the
verdict the screen trusts; opened in headless Chromium, its 3-D view draws
the parts (the canvas has non-background pixels).
"""

from __future__ import annotations

import base64
import io
import json
import re

import pytest

from mehpp_cad.cli import main

from conftest import DESIGNS


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    import os

    work = tmp_path_factory.mktemp("anywhere")
    cwd = os.getcwd()
    os.chdir(work)   # no designs/ here: the shipped baseline is found, exports/ goes here
    try:
        assert main(["run"]) == 0
    finally:
        os.chdir(cwd)
    return work / "exports" / "baseline"


def test_run_from_any_directory_uses_the_shipped_baseline(export):
    assert (export / "report.html").is_file() and (export / "membrane.stl").is_file()


def test_the_builders_page_has_every_section(export):
    html = (export / "report.html").read_text(encoding="utf-8")
    md = (export / "report.md").read_text(encoding="utf-8")
    for heading in ("Builder&#x27;s page", "Bill of materials", "Print guidance (PreForm)",
                    "Assembly"):
        assert f"<h2>{heading}</h2>" in html, heading
    assert (export / "cross_section.png").is_file() and "cross_section.png" in md
    for item in ("inner magnets (membrane)", "outer magnets (housing)", "Silpoxy", "Loctite 401",
                 "pneumatic hose", "fluid hose", "resin 4.13 mL"):
        assert item in md, item
    assert "keep supports off" in md and "8/8 checks passed" in md
    assert md.count("north pole towards +z") >= 2
    assert html.count("<svg") >= 4 + 3   # the previews and the assembly steps' pictures


def test_the_controller_levels_come_from_the_trusted_verdict(export):
    from mehpp_cad.design import load_design
    from mehpp_cad.screen import screen

    # `mehpp run` screens with the FE unless told otherwise
    levels = screen(load_design(DESIGNS / "baseline.toml"), hifi=True, section_model="fe").controller_levels()
    assert levels.source == "section_fe"
    md = (export / "report.md").read_text(encoding="utf-8")
    m = re.search(r"alternate the chamber pressure between ([-0-9.]+) kPa and ([-0-9.]+) kPa", md)
    assert m, md[:500]
    assert float(m.group(1)) == pytest.approx(levels.p_high_kpa, rel=1e-3)
    assert float(m.group(2)) == pytest.approx(levels.p_low_kpa, rel=1e-3)
    # regression pin (the code's own output, 2026-12): the FE section model's loop, ending at the
    # FE's located fold, its turning point interpolated (23.13 / -3.91 at the farthest arc state
    # before the pocket corner was refined; 17.27 / -3.37 at the last grid height before the fold)
    assert levels.p_high_kpa == pytest.approx(23.04, abs=0.05)
    assert levels.p_low_kpa == pytest.approx(-3.90, abs=0.05)


def test_the_page_in_headless_chromium_shows_the_section_parts_print_guidance_and_3d_view(
        export, tmp_path):
    from PIL import Image

    from test_report import DevTools, find_chromium

    dt = DevTools(find_chromium(), tmp_path / "profile")
    try:
        target = dt.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = dt.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        dt.call("Page.enable", session=sid)
        dt.call("Target.setAutoAttach", {"autoAttach": True, "waitForDebuggerOnStart": False,
                                         "flatten": True}, session=sid)
        dt.call("Emulation.setDeviceMetricsOverride", {"width": 1280, "height": 900,
                                                       "deviceScaleFactor": 1, "mobile": False},
                session=sid)
        dt.call("Page.navigate", {"url": (export / "report.html").resolve().as_uri()}, session=sid)
        dt.wait_event("Page.loadEventFired", timeout=60)
        # the done-when of issue 13: the page as shown has the cross-section (decoded, laid
        # out at a readable size), the parts list and the print guidance as tables
        shown = json.loads(dt.call("Runtime.evaluate", {
            "expression": "(() => { const img = document.querySelector('img[data-name=\"cross_section.png\"]');"
                          " const r = img ? img.getBoundingClientRect() : null;"
                          " const table = h => { let e = Array.from(document.querySelectorAll('h2'))"
                          ".find(x => x.textContent === h); while (e && e.tagName !== 'TABLE')"
                          " e = e.nextElementSibling; return e ? e.rows.length : 0; };"
                          " return JSON.stringify({section: img ? [img.complete, img.naturalWidth,"
                          " r.width, r.height] : null, bom: table('Bill of materials'),"
                          " print: table('Print guidance (PreForm)'),"
                          " text: document.body.innerText}); })()",
            "returnByValue": True}, session=sid)["result"]["value"])
        rect = json.loads(dt.call("Runtime.evaluate", {
            "expression": "(() => { const f = document.querySelector('iframe[title=assembly]');"
                          " f.scrollIntoView(); const r = f.getBoundingClientRect();"
                          " return JSON.stringify([r.x, r.y, r.width, r.height]); })()",
            "returnByValue": True}, session=sid)["result"]["value"])
        dt.idle(4.0)   # the viewer decodes its model and renders
        png = base64.b64decode(dt.call("Page.captureScreenshot", {"format": "png"},
                                       session=sid)["data"])
    finally:
        dt.close()
    complete, natural, shown_w, shown_h = shown["section"]
    assert complete and natural > 500 and shown_w > 500 and shown_h > 300, shown["section"]
    assert shown["bom"] >= 1 + 10 and shown["print"] == 1 + 4, shown   # header + rows
    for words in ("inner magnets (membrane)", "resin 4.13 mL", "keep supports off",
                  "8/8 checks passed"):
        assert words in shown["text"], words
    x, y, w, h = (int(round(v)) for v in rect)
    assert w > 300 and h > 300
    img = Image.open(io.BytesIO(png)).convert("RGB").crop((x + 4, y + 4, x + w - 4, y + h - 4))
    (tmp_path / "viewer.png").write_bytes(png)
    import numpy as np

    px = np.asarray(img, dtype=int).reshape(-1, 3)
    colours, counts = np.unique(px, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    drawn = float(np.mean(np.abs(px - background).sum(axis=1) > 60))
    # the baseline's parts fill about a third of the view; the no-WebGL note is a line of text
    assert drawn > 0.05, (drawn, background)


def test_the_3d_view_renders_in_a_plain_headless_screenshot(export, tmp_path):
    """`chromium --headless --screenshot`, as a person checks a page, of the report's 3-D view
    embedded exactly as report.html embeds it. At HEAD of issue 13's audit the sandboxed
    iframe (an out-of-process frame) came out as a blank white box there (0.5 % of the
    pixels drawn: its border) while the same viewer alone drew 28 %."""
    import subprocess

    import numpy as np
    from PIL import Image

    from test_report import find_chromium

    html = (export / "report.html").read_text(encoding="utf-8")
    frame = re.search(r'<iframe title="assembly"[^>]*></iframe>', html, re.S)
    assert frame
    page = tmp_path / "viewer.html"
    page.write_text("<!DOCTYPE html><html><head><style>body{margin:0}iframe{width:1000px;"
                    "height:560px;border:0}</style></head><body>" + frame.group(0)
                    + "</body></html>", encoding="utf-8")
    shot = tmp_path / "viewer.png"
    subprocess.run([find_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                    "--enable-unsafe-swiftshader", "--hide-scrollbars", "--window-size=1000,560",
                    "--virtual-time-budget=8000", f"--user-data-dir={tmp_path / 'profile'}",
                    f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120, check=False)
    px = np.asarray(Image.open(shot).convert("RGB"), dtype=int).reshape(-1, 3)
    colours, counts = np.unique(px, axis=0, return_counts=True)
    drawn = float(np.mean(np.abs(px - colours[np.argmax(counts)]).sum(axis=1) > 60))
    assert drawn > 0.05, drawn   # the parts fill about a quarter of the view
