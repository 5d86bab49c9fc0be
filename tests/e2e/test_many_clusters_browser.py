"""200 clusters in a real browser: after a person builds them in the Scenario tab, the cluster labels a page
shows stay readable (no two overlap in its own view, at the size it draws them) at 1440 x 900, zoomed out too,
and at 1280 x 720; and a click on Pause is answered in the page while the game trains. (How fast:
bench/bench_pause.py; tests assert no timings.)"""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest

from core.model.params import GameParams
from dashboard import scene as sb
from dashboard.scene_paths import cluster_label
from dashboard.scene_view import CLUSTER_LABEL_SCALE
from tests.helpers import close_notifications, one_torch_thread, small_dashboard, type_into

pytestmark = pytest.mark.browser

SHOWN = """(names) => {
  // Which of the scene nodes ``names`` the page shows (present and visible).
  const state = window.__viserSceneTree.getState();
  return names.filter((n) => state[n] && state[n].visibility !== false);
}"""


@pytest.fixture(scope="module")
def app():
    """A dashboard on an 8-cluster scenario, waiting for Start; the tests build the 200-cluster one in the
    page's Scenario tab, as a person does."""
    with (
        one_torch_thread(),
        small_dashboard(game=GameParams(nop_epochs=100_000, rounds=50), training_nice=10) as a,
    ):
        yield a


@contextlib.contextmanager
def page_on(app, browser, width: int, height: int, clusters: int | None = 200):
    """A page on the dashboard (skipped unless it has ``clusters`` clusters: the first test builds them)."""
    if clusters is not None and app.latest.scenario.num_clusters != clusters:
        pytest.skip(f"the {clusters}-cluster scenario is built by the first test")
    context = browser.new_context(viewport={"width": width, "height": height})
    page = context.new_page()
    page.set_default_timeout(180_000)
    try:
        page.goto(app.url)
        page.wait_for_function("() => window.__viserSceneTree?.getState()['/wsn/sensors']")
        page.get_by_role("tab", name="UAV").wait_for()
        close_notifications(page)
        yield page
    finally:
        context.close()


def label_boxes(app, client, shown: set[str]) -> dict[str, tuple[float, float, float, float]]:
    """The shown labels' boxes (x0, y0, x1, y1) in the page's canvas, from its camera."""
    camera = client.camera
    w, h = camera.image_width, camera.image_height
    em = 12.0 * CLUSTER_LABEL_SCALE * h / 800.0
    boxes = {}
    for k in range(app.latest.scenario.num_clusters):
        name = cluster_label(k)
        if name not in shown:
            continue
        handle = app.server.scene._handle_from_node_name[name]
        x, y = sb.project_to_screen(
            np.asarray(handle.position, dtype=float)[None, :],
            camera.position,
            camera.look_at,
            np.rad2deg(camera.fov),
            w,
            h,
        )[0]
        lw, lh = sb.label_size_px(handle.text, em)
        top = y - lh if handle.anchor.startswith("bottom") else y
        boxes[name] = (x - lw / 2, top, x + lw / 2, top + lh)
    return boxes


def labels_readable(app, page, client, least: int, when: str = "") -> None:
    """No two labels the page shows overlap (waiting a while for the page to thin them), and it shows at
    least ``least``."""
    clash, shown = overlapping(app, page, client)
    assert not clash, f"{when}{len(clash)} pairs of labels overlap, e.g. {clash[:5]} ({len(shown)} shown)"
    assert len(shown) >= least, f"{when}only {len(shown)} of 200 clusters keep a label"


def overlapping(app, page, client, timeout: float = 30.0) -> tuple[list, set[str]]:
    """The pairs of labels that overlap in the page (waiting up to ``timeout`` for none), and those shown."""
    names = [cluster_label(k) for k in range(app.latest.scenario.num_clusters)]
    deadline = time.monotonic() + timeout
    while True:
        shown = set(page.evaluate(SHOWN, names))
        items = sorted(label_boxes(app, client, shown).items())
        clash = [
            (a, b)
            for i, (a, p) in enumerate(items)
            for b, q in items[i + 1 :]
            if p[2] > q[0] and q[2] > p[0] and p[3] > q[1] and q[3] > p[1]
        ]
        if not clash or time.monotonic() > deadline:
            return clash, shown
        time.sleep(1.0)


def test_at_200_clusters_the_labels_a_page_shows_never_overlap(app, browser):
    with page_on(app, browser, 1440, 900, clusters=None) as page:
        client = max(app.server.get_clients().values(), key=lambda c: c.client_id)
        # The person builds a 200-cluster deployment in the Scenario tab.
        page.get_by_role("tab", name="Scenario", exact=True).first.click()
        type_into(page, "Sensors", "2000", then="Tab")
        type_into(page, "Clusters K", "200", then="Tab")
        page.get_by_role("button", name="New scenario", exact=True).click()
        deadline = time.monotonic() + 180
        while app.latest.scenario.num_clusters != 200 and time.monotonic() < deadline:
            time.sleep(0.5)
        assert app.latest.scenario.num_clusters == 200
        page.wait_for_function(
            "() => Object.keys(window.__viserSceneTree.getState()).filter("
            "(n) => n.startsWith('/wsn/labels/')).length >= 25"
        )
        time.sleep(3.0)  # the camera re-aimed at the new area
        labels_readable(app, page, client, 25)
        # ... and zooms out with the mouse wheel: the labels are thinned, never piled up.
        page.mouse.move(500, 370)
        for _ in range(4):
            page.mouse.wheel(0, 400)
            time.sleep(0.3)
        time.sleep(2.0)
        labels_readable(app, page, client, 10, "zoomed out: ")


def test_a_1280_by_720_page_shows_the_200_labels_it_can_without_overlap(app, browser):
    with page_on(app, browser, 1280, 720) as page:
        time.sleep(3.0)  # the page's own layout, camera and labels
        client = max(app.server.get_clients().values(), key=lambda c: c.client_id)
        labels_readable(app, page, client, 25)


def test_pause_is_answered_in_the_page_at_200_clusters(app, browser):
    with page_on(app, browser, 1440, 900) as page:
        page.get_by_role("tab", name="Run", exact=True).first.click()
        page.get_by_role("button", name="Start", exact=True).click()
        deadline = time.monotonic() + 300
        while app.latest.epoch < 3 and time.monotonic() < deadline:
            time.sleep(0.5)
        assert app.latest.epoch >= 3, "the game trains"
        page.get_by_role("button", name="Pause", exact=True).click()
        page.wait_for_function(
            "() => [...document.querySelectorAll('p')].some((p) => /^State:.*paus/.test(p.innerText))",
            timeout=60_000,
        )
        deadline = time.monotonic() + 120
        while not app.latest.paused and time.monotonic() < deadline:
            time.sleep(0.2)
        assert app.latest.paused
