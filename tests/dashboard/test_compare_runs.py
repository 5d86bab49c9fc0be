"""The Runs tab's "Compare runs": the figures and the table drawn from real recorded runs, and the panel's
checkboxes and Compare button clicked the way viser clicks them (assigning ``handle.value``)."""

from __future__ import annotations

import json
import shutil

import pytest

from core.model.params import GameParams
from core.runs.compare import differing_settings, load_runs
from dashboard.app import DashboardApp, DashboardConfig
from dashboard.run_comparison import differences_markdown, energy_overlay_figure, routes_figure
from dashboard.viser_internals import GuiUpdateMessage
from tests.helpers import deliver, one_torch_thread, small_scenario
from tests.helpers import record_tiny_run as record


@pytest.fixture(autouse=True)
def _one_thread():
    with one_torch_thread():
        yield


def figure(handle_or_figure) -> dict:
    return json.loads(handle_or_figure.to_json())


def test_the_overlay_has_one_curve_per_run_and_the_maps_one_route_each(tmp_path):
    folders = [record(tmp_path, seed)[0] for seed in (1, 2, 3)]
    runs = load_runs(folders)
    overlay = figure(energy_overlay_figure(runs))
    assert [t["name"] for t in overlay["data"]] == [r.name for r in runs]
    for trace, run in zip(overlay["data"], runs):
        assert trace["x"][-1] == len(run.epochs)
        assert trace["y"][-1] == pytest.approx(run.best_route_energy_j / 1000.0, rel=1e-5)
    maps = figure(routes_figure(runs))
    routes = [t for t in maps["data"] if t["name"].endswith(" route")]
    assert [t["name"] for t in routes] == [f"{r.name} route" for r in runs]
    assert [t["xaxis"] for t in routes] == ["x", "x2", "x3"]
    for trace, run in zip(routes, runs):  # the base, each sink in visiting order, the base (one sortie)
        assert len(trace["x"]) == run.scenario.num_clusters + 2
        sinks = run.scenario.positions[run.heads[run.order]] / 1000.0
        assert trace["x"][1:-1] == pytest.approx(sinks[:, 0].tolist())
    layout = maps["layout"]
    assert layout["xaxis2"]["matches"] == "x" and layout["yaxis3"]["matches"] == "y"  # tied axes
    titles = " ".join(a["text"] for a in layout["annotations"])
    assert all(r.name in titles for r in runs)
    table = differences_markdown(runs, differing_settings(runs))
    assert "| `seed` | 1 | 2 | 3 |" in table and "uav." not in table
    same = load_runs([folders[0], shutil.copytree(folders[0], tmp_path / "copy")])
    assert differences_markdown(same, differing_settings(same)) == "**Settings:** all the same in the 2 runs."


def dashboard(tmp_path, **changes) -> DashboardApp:
    for seed in (1, 2):
        record(tmp_path, seed)
    return DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=400, rounds=2),
            autostart=False,
            baseline_time_limit_s=0.2,
            runs_root=tmp_path,
            runs_hz=1e-4,  # the listing is read once, then on Refresh clicks: the test says when
            **changes,
        )
    )


@pytest.fixture
def app(tmp_path):
    a = dashboard(tmp_path)
    assert a.trainer.wait_ready(30)
    yield a
    a.close()


def boxes(runs_tab) -> dict:
    return {box.label: box for box in runs_tab.compare_boxes if box.visible}


def test_ticked_runs_are_compared_and_one_run_is_refused(app, tmp_path):
    tab = app.panel.runs
    tab.refresh_button.value = True
    shown = boxes(tab)
    assert {"gf-dueling-seed1", "gf-dueling-seed2"} <= set(shown)
    shown["gf-dueling-seed1"].value = True
    tab.compare_button.value = True
    assert tab.compare_message.content == "⚠ choose 2 to 4 runs to compare (1 run chosen)"
    assert not tab.compare_energy.visible
    shown["gf-dueling-seed2"].value = True
    tab.compare_button.value = True
    assert tab.compare_message.content.startswith("Comparing 2 runs"), tab.compare_message.content
    assert tab.compare_energy.visible and tab.compare_routes.visible
    names = [t["name"] for t in figure(tab.compare_energy.figure)["data"]]
    assert sorted(names) == ["gf-dueling-seed1", "gf-dueling-seed2"]
    assert "`seed`" in tab.compare_settings.content

    newer = shutil.copytree(tmp_path / "gf-dueling-seed1", tmp_path / "a-newer-run")
    (newer / "history.jsonl").touch()  # the newest write: listed first from now on
    tab.refresh_button.value = True
    shown = boxes(tab)
    assert not shown["a-newer-run"].value  # a new run comes unticked; the ticked ones keep their ticks
    assert shown["gf-dueling-seed1"].value and shown["gf-dueling-seed2"].value
    assert shown["a-newer-run"].order < shown["gf-dueling-seed1"].order  # ordered as the listing
    shutil.rmtree(tmp_path / "gf-dueling-seed2")
    tab.refresh_button.value = True
    assert "gf-dueling-seed2" not in boxes(tab)
    assert tab.chosen_runs() == ["gf-dueling-seed1"]


def test_a_watching_page_cannot_tick_runs_or_compare(tmp_path):
    """With a control token the checkboxes are shared inputs a watcher sees read-only: its tick and its
    Compare press are refused where the server receives them; the presenter's comparison is what it sees."""
    a = dashboard(tmp_path, control_token="s3cret")
    try:
        assert a.trainer.wait_ready(30)
        tab = a.panel.runs
        tab.refresh_button.value = True
        shown = boxes(tab)
        for box in shown.values():
            assert box._impl.uuid in a.access._read_only  # every page is told it is disabled
        seed1 = shown["gf-dueling-seed1"]
        deliver(a.server, 9, GuiUpdateMessage(seed1._impl.uuid, {"value": True}))
        deliver(a.server, 9, GuiUpdateMessage(tab.compare_button._impl.uuid, {"value": True}))
        assert not seed1.value and tab.compare_message.content == ""
        assert [r.what for r in a.access.refused] == ["'gf-dueling-seed1' = True", "'Compare'"]
        a.access.unlock(9, "s3cret")  # the presenter's page: its ticks are taken
        for name in ("gf-dueling-seed1", "gf-dueling-seed2"):
            deliver(a.server, 9, GuiUpdateMessage(shown[name]._impl.uuid, {"value": True}))
        assert tab.chosen_runs() == ["gf-dueling-seed2", "gf-dueling-seed1"]
        tab.compare_button.value = True  # its click (viser calls back only for a connected page)
        assert tab.compare_message.content.startswith("Comparing 2 runs"), tab.compare_message.content
    finally:
        a.close()
