"""The HTML pages in a real browser: a playback page and a qualification report in headless Chromium.

Each page is opened from file:// with every network request refused (the pages must be
self-contained), the test waits for the content (the Meshcat scene with its animation playing;
the report's embedded plot decoded), takes a screenshot, checks that it is not blank (pixel
variance and distinct colours) and that the page raised no JavaScript error and logged no console
error. The screenshots stay in pytest's tmp folder (printed with ``-s``).

Needs the ``browser`` extra (playwright, the Python package) and Debian's chromium
(``apt-get install chromium``; ``.ci/run`` installs it where apt can); playwright's own browser
download is not used. Without either, every test here is skipped with that reason.
"""

import io
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 800}

PAGE_TIMEOUT_MS = 120_000
"""How long a page may take to draw (ms): a wait returns as soon as the page is ready; on a machine whose
cores the rest of the suite shares (pytest -n), software WebGL can take tens of seconds."""


def chromium_path() -> str | None:
    for candidate in (os.environ.get("FLIGHT_DIAGRAMS_CHROMIUM"), "/usr/bin/chromium", shutil.which("chromium"),
                      shutil.which("chromium-browser")):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="module")
def browser_context(tmp_path_factory):
    """A headless Chromium (Debian's, driven by playwright) with a fresh profile; skips when absent."""
    try:
        from playwright.sync_api import Error, sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install -e '.[browser]')")
    executable = chromium_path()
    if executable is None:
        pytest.skip("no chromium executable (/usr/bin/chromium; apt-get install chromium)")
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        try:
            context = p.chromium.launch_persistent_context(
                str(profile), executable_path=executable, args=CHROMIUM_FLAGS, headless=True, viewport=VIEWPORT)
        except Error as err:
            pytest.skip(f"chromium at {executable} does not start: {str(err).splitlines()[0]}")
        yield context
        context.close()


class Visit:
    """One page load: refuses the network, collects page errors and console errors."""

    def __init__(self, context, path: Path):
        self.page = context.new_page()
        self.errors, self.refused = [], []
        self.page.on("pageerror", lambda err: self.errors.append(f"pageerror: {err}"))
        self.page.on("console", lambda msg: self.errors.append(f"console.{msg.type}: {msg.text}")
                     if msg.type == "error" else None)
        self.page.route("**/*", self._route)
        self.page.goto(path.resolve().as_uri(), wait_until="load")

    def _route(self, route):
        url = route.request.url
        if url.startswith(("file:", "data:", "blob:")):
            route.continue_()
        else:
            self.refused.append(url)
            route.abort()

    def screenshot(self, path: Path, element=None) -> np.ndarray:
        from PIL import Image

        data = (element or self.page).screenshot(path=str(path))
        print(f"screenshot: {path}", file=sys.stderr)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=float)

    def close(self):
        self.page.close()


def synthetic_trace(vehicle: str, duration_s: float, step_s: float = 0.01):
    """A climbing, yawing vehicle's trace (the plant-state columns playback reads, and a vehicle marker)."""
    from qualification import playback
    from qualification.traces import Trace

    t = np.arange(round(duration_s / step_s) + 1) * step_s
    yaw = 0.5 * t
    columns = ["time_s", *playback.POSITION, *playback.ATTITUDE]
    data = [t, 0.5 * t, 0.2 * t, 0.1 + 0.5 * t, np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)]
    if vehicle == "rdd2":
        columns += [*playback.REFERENCE, "controller.rotor_command.1"]
        data += [0.5 * t + 0.05, 0.2 * t, 0.1 + 0.5 * t, np.full_like(t, 0.4)]
    else:
        columns += ["surrogate.controls.throttle"]
        data += [np.full_like(t, 0.6)]
    return Trace(tuple(columns), np.column_stack(data))


def assert_not_blank(pixels: np.ndarray, what: str):
    assert pixels.size > 0, what
    spread = float(pixels.std())
    colours = len(np.unique(pixels.reshape(-1, 3).astype(np.uint8), axis=0))
    assert spread > 10.0 and colours > 50, f"{what} looks blank: pixel std {spread:.1f}, {colours} colours"


def test_playback_page_renders_the_scene(browser_context, tmp_path):
    from qualification import cli

    trace = synthetic_trace("rdd2", duration_s=4.0).write_csv(tmp_path / "trace.csv")
    page_path = tmp_path / "playback.html"
    assert cli.main(["playback", "rdd2/truth", "--trace", str(trace), "--out", str(page_path)]) == 0
    visit = Visit(browser_context, page_path)
    try:
        visit.page.wait_for_selector("#meshcat-pane canvas", state="visible", timeout=PAGE_TIMEOUT_MS)
        # the scene is built and the recording plays: the animator's clock runs
        visit.page.wait_for_function(
            "() => window.viewer && viewer.animator && viewer.animator.playing && viewer.animator.mixer.time > 0.5",
            timeout=PAGE_TIMEOUT_MS)
        names = visit.page.evaluate(
            "() => { const n = []; viewer.scene.traverse(o => n.push(o.name)); return n; }")
        for name in ("flight", "vehicle", "model", "rotor1", "trail", "reference", "waypoints", "ground"):
            assert name in names, name
        visit.page.click("text=Open Controls")  # the timeline (Animations: play, pause, reset, time)
        visit.page.wait_for_selector("text=Animations", timeout=5_000)
        for control in ("play", "pause", "reset"):
            assert visit.page.locator(f".dg .property-name:text-is('{control}')").count() >= 1, control
        canvas = visit.page.locator("#meshcat-pane canvas").first
        pixels = visit.screenshot(tmp_path / "playback-canvas.png", canvas)
        assert_not_blank(pixels, "the Meshcat canvas")
        assert_not_blank(visit.screenshot(tmp_path / "playback-page.png"), "the playback page")
        visit.page.wait_for_timeout(500)
        assert visit.errors == [], visit.errors
        assert visit.refused == [], f"the page fetched from the network: {visit.refused}"
    finally:
        visit.close()


def test_qualification_report_renders(browser_context, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from qualification import playback, reports
    from qualification.checks import Check, compare
    from vehicles.missions import mission

    trace = synthetic_trace("cubs2", duration_s=3.0, step_s=0.02)
    data = trace.data
    fig, ax = plt.subplots(figsize=(6, 4), dpi=80)
    ax.plot(trace.time_s, trace.column("plant.state.position_world.z"), label="altitude")
    ax.set_xlabel("time [s]"), ax.set_ylabel("z [m]"), ax.legend(), ax.grid(alpha=0.3)
    checks = [compare("altitude", "max altitude", float(data[:, 3].max()), ">=", 1.0, "m"),
              Check("altitude", "a failing example", False, 2.0, 1.0, "<=", "m")]
    page_html = playback.for_report(mission("cubs2", "altitude"), trace)
    reports.write_mission(tmp_path, "cubs2", "altitude", checks, {"max_altitude_m": float(data[:, 3].max())},
                          trace, figures={"altitude": fig}, description="A synthetic trace for the browser test.",
                          playback_html=page_html)
    visit = Visit(browser_context, tmp_path / "report.html")
    try:
        visit.page.wait_for_function(
            "() => [...document.images].length > 0 && [...document.images].every(i => i.complete && i.naturalWidth > 0)",
            timeout=PAGE_TIMEOUT_MS)
        assert visit.page.locator("h1").inner_text() == "CUBS2 mission altitude"
        assert visit.page.locator("td.pass").count() == 1 and visit.page.locator("td.fail").count() == 1
        assert visit.page.locator("a[href='playback.html']").count() == 1
        assert_not_blank(visit.screenshot(tmp_path / "report.png"), "the report")
        assert visit.errors == [], visit.errors
        assert visit.refused == [], f"the report fetched from the network: {visit.refused}"
        visit.page.click("a[href='playback.html']")  # the link leads to a working playback page
        visit.page.wait_for_function("() => window.viewer && viewer.animator && viewer.animator.mixer.time > 0.2",
                                     timeout=PAGE_TIMEOUT_MS)
        assert_not_blank(visit.screenshot(tmp_path / "report-playback.png"), "the linked playback page")
        assert visit.errors == [], visit.errors
        assert visit.refused == [], visit.refused
    finally:
        visit.close()
