"""A new area re-aims every open page's camera: after a person orbited the view, a new
3 km x 3 km scenario lands framed and upright in both pages, without a reload. A page's own view settings
hold on the rebuilt scene's new nodes (its visibility is sent to it alone, the new nodes to every page)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from core.model.params import GameParams, ScenarioParams
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import VISIBLE, small_scenario

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def app():
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,  # no UAV moves, no redraws: the browser's software WebGL costs a core
            scenario=small_scenario(),
            game=GameParams(nop_epochs=200, rounds=2),
            autostart=False,
            baseline_time_limit_s=0.2,
        )
    )
    assert a.trainer.wait_ready(30)
    yield a
    a.close()


def wait_for(predicate, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {predicate}")


def ground_in_view(camera, frame) -> tuple[np.ndarray, np.ndarray]:
    """The ground's corners in the page's normalised device coordinates, and the camera's right vector."""
    from viser import transforms as tf

    r = tf.SO3(np.asarray(camera.wxyz)).as_matrix()  # OpenCV convention: +z looks, -y is up, +x right
    look, up, right = r[:, 2], -r[:, 1], r[:, 0]
    cx, cy, _ = frame.centre
    w, d = frame.size
    corners = np.array([[cx + sx * w / 2, cy + sy * d / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    rel = corners - np.asarray(camera.position)
    depth = rel @ look
    tan_y = np.tan(camera.fov / 2)
    ndc = np.column_stack([(rel @ right) / depth / (tan_y * camera.aspect), (rel @ up) / depth / tan_y])
    return ndc, right


def test_a_new_area_reaims_every_open_page(app, browser):
    contexts = [browser.new_context(viewport={"width": 1440, "height": 900}) for _ in range(2)]
    pages = [c.new_page() for c in contexts]
    try:
        for page in pages:
            page.set_default_timeout(60_000)
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/wsn/sensors']"
            )
        wait_for(lambda: len(app.server.get_clients()) == 2)
        clients = list(app.server.get_clients().values())
        wait_for(lambda: all(c.camera.update_timestamp > 0 for c in clients))
        # The presenter orbits and pans the first page's view (a drag across the canvas).
        page = pages[0]
        page.mouse.move(500, 300)
        page.mouse.down()
        page.mouse.move(760, 420, steps=12)
        page.mouse.up()
        page.mouse.move(500, 300)
        page.mouse.down(button="right")
        page.mouse.move(300, 200, steps=8)
        page.mouse.up(button="right")
        # ... and hides the cluster labels in its own view (the other page keeps them).
        page.get_by_role("tab", name="View").click()
        page.get_by_text("Cluster labels").first.click()
        page.wait_for_function(f"() => ({VISIBLE})('/wsn/labels/c0') === false")
        before = {c.client_id: np.asarray(c.camera.look_at).copy() for c in clients}
        old_frame = app.scene.frame
        scenario = app.new_scenario(
            ScenarioParams(num_sensors=60, num_clusters=6, width_m=3000.0, depth_m=3000.0), seed=3
        )
        wait_for(lambda: app.latest.scenario is scenario and app.scene.frame is not old_frame)
        assert app.scene.frame.size[0] == pytest.approx(app.scene.frame.size[1], rel=0.3)  # a square area
        for c in clients:
            # framed in the page's scene band, between its floating panels (``dashboard.layout``)
            view = app.tabs.tab(c.client_id)
            box = view.layout.view_box(view.options.show_legend)
            expected_position, expected_look_at = app.scene.camera_pose(
                aspect=float(np.clip(c.camera.aspect, 0.5, 4.0)), view_box=box
            )
            # the page reports its camera back: it moved to the new pose
            wait_for(lambda c=c, e=expected_look_at: np.allclose(c.camera.look_at, e, atol=1e-2))
            wait_for(lambda c=c, e=expected_position: np.allclose(c.camera.position, e, atol=1e-2))
            assert not np.allclose(before[c.client_id], expected_look_at, atol=1e-2)
            ndc, right = ground_in_view(c.camera, app.scene.frame)
            assert np.all(np.abs(ndc) <= 1.0), f"page {c.client_id}: ground corners at {ndc.round(2)}"
            x0, x1, y0, y1 = box
            fills = max(np.ptp(ndc[:, 0]) / (x1 - x0), np.ptp(ndc[:, 1]) / (y1 - y0))
            assert fills > 0.6, f"the area fills only {fills:.0%} of the page's scene band"
            assert abs(right[2]) < 1e-3, f"page {c.client_id} is rolled: right = {right}"
            assert np.allclose(c.camera.up_direction, (0, 0, 1))
        # The new scenario's labels are new nodes: hidden in the first page (its choice), shown in the other,
        # and still so once the first page's visibility has been sent again (a second after the rebuild).
        assert app.latest.scenario.num_clusters == 6
        pages[0].wait_for_function(f"() => ({VISIBLE})('/wsn/labels/c5') === false")
        time.sleep(1.5)
        for k in range(6):
            assert pages[0].evaluate(VISIBLE, f"/wsn/labels/c{k}") is False
            assert pages[1].evaluate(VISIBLE, f"/wsn/labels/c{k}") is True
    finally:
        for c in contexts:
            c.close()
