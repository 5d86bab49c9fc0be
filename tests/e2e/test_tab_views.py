"""Each browser tab's own view, in two browser contexts: view toggles, Game/Central, replay while training
goes on, a sink picked by hand, the per-cluster table and figure downloads change only the tab that asked."""

from __future__ import annotations

import re
import time
from types import SimpleNamespace

import numpy as np
import pytest

from core.model.params import GameParams
from core.model.scenario import paper_scenario
from dashboard import scene as sb
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import VIEWPORT, VISIBLE

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def app():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(max(1, threads - 1))
    a = DashboardApp(
        DashboardConfig(
            port=0,
            show_uav=False,  # no UAV moves, no redraws: the browser's software WebGL costs a core
            scenario=paper_scenario(0),
            game=GameParams(nop_epochs=4000, rounds=5),
            autostart=True,
            baseline_time_limit_s=1.0,
        )
    )
    assert a.trainer.wait_ready(60)
    yield a
    a.close()
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def pages(app, browser):
    out = []
    for _ in range(2):
        context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        page = context.new_page()
        page.set_default_timeout(60_000)
        page.goto(app.url)
        page.wait_for_function(
            "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
        )
        out.append((context, page))
        deadline = time.monotonic() + 30
        while len(app.tabs.tabs) < len(out) and time.monotonic() < deadline:
            time.sleep(0.1)
    assert len(app.tabs.tabs) == 2
    yield [p for _, p in out]
    for context, _ in out:
        context.close()


def visible(page, name):
    return page.evaluate(VISIBLE, name)


def wait_visible(page, name, value, timeout=20.0):
    page.wait_for_function(
        f"(name) => ({VISIBLE})(name) === {str(value).lower()}", arg=name, timeout=timeout * 1000
    )


def tab_of(app, index):
    return sorted(app.tabs.tabs, key=lambda t: t.client.client_id)[index]


def test_view_toggles_and_the_scene_choice_are_per_tab(app, pages):
    a, b = pages
    # Started with show_uav=False: the UAV model is hidden in both pages and not moved at all.
    wait_visible(a, "/uav/model", False)
    wait_visible(b, "/uav/model", False)
    assert not any(t.options.show_uav for t in app.tabs.tabs)
    first = np.array(app.scene.uav.position, copy=True)
    time.sleep(1.0)
    assert np.array_equal(app.scene.uav.position, first)
    wait_visible(a, "/wsn/labels/c0", True)
    a.get_by_role("tab", name="View").click()
    a.get_by_text("Cluster labels").first.click()
    wait_visible(a, "/wsn/labels/c0", False)
    time.sleep(1.0)
    assert visible(b, "/wsn/labels/c0") is True
    # "Central" in one tab: only the central-sink route there (the game's route and sinks go too)
    a.get_by_role("tab", name="Limbic vs central").click()
    a.get_by_label("Show in the scene (this tab)").click()
    a.get_by_role("option", name="Central").click()
    wait_visible(a, "/baseline/route", True)
    wait_visible(a, "/uav/route", False)
    assert visible(a, "/wsn/sinks") is False
    assert visible(b, "/uav/route") is True and visible(b, "/baseline/route") is False
    # and back to the defaults
    a.get_by_role("tab", name="View").click()
    a.get_by_role("button", name="Restore view defaults").click()
    wait_visible(a, "/uav/route", True)
    wait_visible(a, "/wsn/labels/c0", True)


def test_replay_in_one_tab_while_training_goes_on(app, pages):
    a, b = pages
    deadline = time.monotonic() + 60
    while app.latest.epoch < 60 and time.monotonic() < deadline:
        time.sleep(0.5)
    a.get_by_role("tab", name="Replay").click()
    # the slider's number box (viser does not tie it to the label): the input in the label's row
    row = "xpath=//label[text()='Epoch']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
    field = a.locator(row).locator("input").last
    field.select_text()
    a.keyboard.type("20")
    a.keyboard.press("Enter")
    a.get_by_text("Replay: epoch 20 of").first.wait_for()
    wait_visible(a, "/tab/replay/route", True)
    wait_visible(a, "/uav/route", False)
    assert visible(b, "/tab/replay/route") is False and visible(b, "/uav/route") is True
    epoch = app.latest.epoch
    time.sleep(2.0)
    assert app.latest.epoch > epoch, "training goes on while a tab replays"
    replayed = tab_of(app, 0).replay.epoch
    assert replayed == 20
    a.get_by_role("button", name="Live").click()
    wait_visible(a, "/uav/route", True)
    wait_visible(a, "/tab/replay/route", False)


def test_a_sink_picked_by_hand_is_priced_at_once_next_to_the_games(app, pages):
    a, b = pages
    a.get_by_role("tab", name="Pick a sink").click()
    a.get_by_text("Pick sinks by clicking sensors").first.click()
    tab = tab_of(app, 0)
    deadline = time.monotonic() + 10
    while not tab.pick.enabled.value and time.monotonic() < deadline:
        time.sleep(0.1)
    # A real click in the canvas reaches the tab's click handler (it may or may not hit a sensor) ...
    calls = []
    original = tab.pick.on_scene_click
    tab.client.scene.remove_click_callback(original)
    tab.client.scene.on_click()(lambda event: (calls.append(event), original(event)))
    deadline = time.monotonic() + 30
    while not calls and time.monotonic() < deadline:  # the page learns of the listener asynchronously
        a.mouse.click(400, 250)
        time.sleep(1.0)
    assert calls, "the click did not reach the server"
    tab.pick.set_picks({})
    # ... and a click straight above a sensor makes it its cluster's sink.
    s, frame = app.latest.scenario, app.scene.frame
    cluster = 9
    node = int(next(n for n in s.members[cluster] if n != s.central_nodes[cluster]))
    x, y = frame.xy(sb.layout_positions(s))[node]
    original(SimpleNamespace(ray_origin=(x, y, 5.0), ray_direction=(0.0, 0.0, -1.0)))
    assert tab.pick.picks == {cluster: node}
    a.get_by_text("Your route (best order)").first.wait_for()
    a.get_by_text(re.compile(r"difference [+-][0-9.,]+ kJ")).first.wait_for()
    wait_visible(a, "/tab/pick/route", True)
    assert visible(b, "/tab/pick/route") is False
    assert tab.pick.picked.heads[cluster] == node
    assert tab.pick.picked.tour_length == pytest.approx(
        s.tour_length(tab.pick.picked.heads, tab.pick.picked.order)
    )
    # clicking the same sensor again releases it
    original(SimpleNamespace(ray_origin=(x, y, 5.0), ray_direction=(0.0, 0.0, -1.0)))
    assert tab.pick.picks == {} and tab.pick.picked is None
    wait_visible(a, "/tab/pick/route", False)


def test_per_cluster_table_sorts_per_tab_and_figures_download(app, pages, tmp_path):
    a, b = pages
    deadline = time.monotonic() + 30
    while app.tabs.side_by_side.breakdown is None and time.monotonic() < deadline:
        time.sleep(0.2)
    a.get_by_role("tab", name="Per cluster").click()
    b.get_by_role("tab", name="Per cluster").click()
    a.get_by_label("Sort by").click()
    a.get_by_role("option", name="cluster").click()
    first = f"C{int(app.latest.scenario.cluster_ids[0])}"
    deadline = time.monotonic() + 10
    while (
        tab_of(app, 0).per_cluster.table.content.split("| C")[1:2] != [f"{first[1:]} "]
        and time.monotonic() < deadline
    ):
        time.sleep(0.2)
    assert tab_of(app, 0).options.sort == "cluster" and tab_of(app, 1).options.sort == "energy saved"
    a.get_by_role("tab", name="Limbic vs central").click()
    a.get_by_text("Download a figure").first.click()  # a folder, closed at first
    with a.expect_download() as svg:
        a.get_by_role("button", name="Download route maps + table (SVG)").click()
    text = (tmp_path / "f.svg").read_text() if svg.value.save_as(tmp_path / "f.svg") is None else ""
    assert "x (km)" in text and "energy saved (kJ)" in text and "base station" in text
    with a.expect_download() as pdf:
        a.get_by_role("button", name="Download route maps + table (PDF)").click()
    pdf.value.save_as(tmp_path / "f.pdf")
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
    with a.expect_download(timeout=60_000) as png:
        a.get_by_role("button", name="Download the 3D view (PNG)").click()
    png.value.save_as(tmp_path / "f.png")
    data = (tmp_path / "f.png").read_bytes()
    assert data.startswith(b"\x89PNG")
    from PIL import Image

    image = np.asarray(Image.open(tmp_path / "f.png"))
    assert image.shape[0] >= 400 and image.std() > 5  # a real picture, not a blank frame
