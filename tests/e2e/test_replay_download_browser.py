"""The dashboard's "Replay as HTML" download: the file the page receives holds the running game's timeline,
frame by frame, and opens offline with no error."""

from __future__ import annotations

import json

import pytest

from core.model.params import GameParams
from tests.helpers import eventually, one_torch_thread, small_dashboard

pytestmark = pytest.mark.browser


def test_the_running_games_replay_downloads_as_one_html_file(browser, tmp_path):
    with one_torch_thread(), small_dashboard(game=GameParams(nop_epochs=300, rounds=2)) as app:
        context = browser.new_context(viewport={"width": 1440, "height": 900}, accept_downloads=True)
        page = context.new_page()
        page.set_default_timeout(60_000)
        try:
            page.goto(app.url)
            page.get_by_role("tab", name="UAV").wait_for()
            page.get_by_role("tab", name="Limbic vs central").click()
            page.get_by_text("Download a figure").first.click()
            button = page.get_by_role("button", name="Replay as HTML (opens offline)")
            page.get_by_role("button", name="Start", exact=True).click()
            eventually(lambda: app.trainer.timeline.last_epoch >= 60, timeout=60)
            eventually(lambda: app.baseline.result(app.latest.scenario) is not None, timeout=30)
            with page.expect_download() as download:
                button.click()
            path = tmp_path / "replay.html"
            download.value.save_as(path)
            page.get_by_text("Replay sent (HTML,").wait_for()
        finally:
            context.close()
        text = path.read_text()
        frames, _ = json.JSONDecoder().raw_decode(text, text.index("[", text.index("Plotly.addFrames(")))
        timeline = app.trainer.timeline
        assert len(frames) >= 2 and int(frames[-1]["name"]) >= 60
        for frame in frames:  # each frame is the timeline's best route at its epoch
            best = timeline.at(int(frame["name"])).best
            assert frame["data"][0]["customdata"] == [-1, *[int(best.heads[k]) for k in best.order], -1]
            assert frame["data"][1]["customdata"] == [int(h) for h in best.heads]
        assert "central-node route (" in text  # the dashboard's central-sink route, priced

    offline = browser.new_context(viewport={"width": 1280, "height": 720}, offline=True)
    errors = []
    try:
        page = offline.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: m.type == "error" and errors.append(m.text))
        page.goto(path.as_uri())
        page.wait_for_selector(".slider-rail-rect")
        assert page.locator(".gtitle").text_content().startswith(f"Epoch {frames[0]['name']} of")
    finally:
        offline.close()
    assert not errors, errors
