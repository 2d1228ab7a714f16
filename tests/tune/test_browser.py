"""The tuner's page in real headless Chromium (Debian's ``chromium``, driven by
Playwright through its executable path): the 3D canvas renders, a waypoint is edited
through the controls, the live image equals a direct render of the same camera, a
``.plan`` is saved from the page, and a second tab shows the same state.

Chromium comes from ``scripts/test.sh`` (apt-get, when missing); outside CI a machine
without it skips these tests, in CI they fail."""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import time

import numpy as np
import pytest

pytestmark = pytest.mark.gl

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",  # WebGL still runs: ANGLE on SwiftShader
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # a tab that is not in front keeps drawing at full rate
    "--disable-renderer-backgrounding",
    "--disable-background-timer-throttling",
    "--disable-backgrounding-occluded-windows",
]


def _need_browser():
    missing = []
    if not os.path.exists(CHROMIUM):
        missing.append("Debian's chromium (apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright (the test extra)")
    if missing:
        if os.environ.get("CI"):
            pytest.fail("browser tests need " + " and ".join(missing))
        pytest.skip("needs " + " and ".join(missing))


@pytest.fixture(scope="module")
def page_app(tuner):
    _need_browser()
    from rastergen.tune.app import TuneApp

    app = TuneApp(tuner, port=0)
    yield app
    app.close()


@pytest.fixture(scope="module")
def browser(page_app):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS, timeout=60000)
        ctx = b.new_context(viewport={"width": 1400, "height": 900})
        ctx.set_default_timeout(30000)
        yield ctx
        ctx.close()
        b.close()


def _open(ctx, url):
    from playwright.sync_api import expect

    page = ctx.new_page()
    page.goto(url)
    # the controls arrive over the websocket once the page has connected
    expect(page.get_by_label("selected", exact=True)).to_be_visible(timeout=60000)
    return page


def _control(page, handle):
    """The input element of a control: in the row of the label that names its handle's
    id (viser's labels point at the handle; a text input has an id of its own)."""
    label = page.locator(f"label[for='{handle._impl.uuid}']")
    row = label.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")
    return row.locator("input, textarea").first


def _live_pixels(page) -> np.ndarray:
    """The live image as the page decoded it (drawn into a canvas, read back)."""
    img = page.locator("p:text-is('live') + div img")
    page.wait_for_function(
        "el => el.complete && el.naturalWidth > 0", arg=img.element_handle(), timeout=30000
    )
    url = img.evaluate(
        """el => { const c = document.createElement('canvas');
        c.width = el.naturalWidth; c.height = el.naturalHeight;
        c.getContext('2d').drawImage(el, 0, 0); return c.toDataURL('image/png'); }"""
    )
    return _png(url)


def _png(data_url: str) -> np.ndarray:
    from PIL import Image

    raw = base64.b64decode(data_url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"))


def _wait_for(pred, timeout=30.0, what="condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def test_the_page_edits_a_waypoint_shows_its_view_and_saves_a_plan(page_app, browser, tuner):
    from PIL import Image
    from playwright.sync_api import expect

    from rastergen.cameras.waypoints import read_qgc
    from rastergen.render import renderer_for

    page = _open(browser, page_app.url)
    # the 3D view: three.js drew the building (WebGL on SwiftShader), not a blank canvas
    canvas = page.locator("canvas[data-engine^='three.js']")
    expect(canvas).to_have_count(1)
    _wait_for(lambda: page_app.frames_sent > 0, what="a live frame")
    time.sleep(2.0)
    shot = _png(canvas.evaluate("c => c.toDataURL('image/png')"))
    assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 50

    # edit through the controls: select waypoint 2, turn it 3 degrees left
    _control(page, page_app.index).fill("2")
    _wait_for(lambda: tuner.selected == 2, what="the selection")
    yaw0 = tuner.path.waypoints[2].yaw_deg
    slider = page.get_by_role("slider").nth(1)  # timeline, yaw, pitch, fov: yaw is 2nd
    slider.focus()
    for _ in range(6):
        page.keyboard.press("ArrowRight")  # step 0.5 deg
    _wait_for(
        lambda: abs(tuner.path.waypoints[2].yaw_deg - (yaw0 + 3.0)) < 1e-6, what="the yaw edit"
    )
    tuner.settle()

    # the live image equals a direct render of the same camera (JPEG: small differences)
    cam = tuner.live_camera()
    direct = renderer_for(tuner.config.render)  # as generate renders: ambient occlusion
    try:
        want = direct.render(tuner.scene, cam, ("rgb",))["rgb"].astype(np.int16)
    finally:
        direct.close()

    def matches() -> bool:
        got = _live_pixels(page)
        return got.shape == want.shape and float(np.abs(got - want).mean()) < 2.5

    _wait_for(matches, what="the live image of the edited camera")
    got = _live_pixels(page).astype(np.int16)
    assert np.percentile(np.abs(got - want), 99) < 24
    # and on screen: the element's screenshot, scaled to its displayed size
    img = page.locator("p:text-is('live') + div img")
    seen = np.asarray(Image.open(io.BytesIO(img.screenshot())).convert("RGB")).astype(np.int16)
    ref = np.asarray(
        Image.fromarray(want.astype(np.uint8)).resize(seen.shape[1::-1], Image.BILINEAR)
    ).astype(np.int16)
    assert float(np.abs(seen - ref).mean()) < 12

    # save a QGroundControl mission from the page
    _control(page, page_app.fname).fill("from-page.plan")
    page.get_by_role("button", name="save", exact=True).click()
    target = tuner.workdir / "from-page.plan"
    _wait_for(target.exists, what="the saved .plan")
    back = read_qgc(target, 0.0)
    assert len(back.poses) == len(tuner.path.waypoints)
    assert back.poses[2][3] == pytest.approx(tuner.path.waypoints[2].yaw_deg, abs=1e-6)
    assert json.loads(target.read_text())["fileType"] == "Plan"

    # upload a waypoint CSV from the page: kept in the working folder, then loaded
    upload = tuner.workdir.parent / "upload-src"
    upload.mkdir(exist_ok=True)
    (upload / "two.csv").write_text("x,y,z,yaw,pitch\n2,-8,3,90,0\n6,-8,3,90,-10\n")
    mine = "x,y,z,yaw,pitch\n0,-9,2,90,0\n"
    (tuner.workdir / "two.csv").write_text(mine)  # a user's file of the same name
    page.locator("input[type=file]").first.set_input_files(str(upload / "two.csv"))
    _wait_for(lambda: len(tuner.path.waypoints) == 2, what="the uploaded path")
    assert (tuner.workdir / "two.csv").read_text() == mine  # kept
    assert (tuner.workdir / "two-1.csv").read_text().splitlines()[1] == "2,-8,3,90,0"
    assert tuner.path.waypoints[1].pitch_deg == -10.0

    # a second tab shows the same state
    other = _open(browser, page_app.url)
    expect(_control(other, page_app.index)).to_have_value("0")
    expect(_control(other, page_app.fname)).to_have_value("two-1.csv")

    # a bad value typed into the page: an error in the page, the server keeps going
    _control(page, page_app.gsd).fill("-4")
    expect(page.get_by_text("target GSD: -4.0").first).to_be_visible()
    other.close()
    page.close()
    tuner.start_label(tuner.starts[0].label)
