"""The Runs tab: the dashboard records every game as a run folder, lists the runs and resumes one.

A real ``DashboardApp`` (port=0, tiny scenario) records under ``tmp_path``; buttons are clicked the way
viser clicks them (assigning ``handle.value``).
"""

from __future__ import annotations

import json
import shutil
import time

import pytest

from core.model.params import GameParams
from core.runs.recorder import CHECKPOINT, CONFIG, HISTORY
from dashboard.app import DashboardApp, DashboardConfig
from dashboard.texts import NO_SELECTION
from tests.helpers import small_scenario, wait_for


@pytest.fixture
def app(tmp_path):
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=400, rounds=2),
            autostart=True,
            baseline_time_limit_s=0.2,
            runs_root=tmp_path,
            runs_hz=1e-4,  # the listing is read once, then on Refresh clicks: the tests say when
        )
    )
    assert a.trainer.wait_ready(30)
    yield a
    a.close()


def history_rows(run_dir) -> int:
    return len((run_dir / HISTORY).read_bytes().splitlines())


def only_run(root):
    (run_dir,) = [d for d in root.iterdir() if d.is_dir()]
    return run_dir


def stopped_run(app, tmp_path):
    """Train the first game a little, Reset (which stops it) and return its run folder."""
    first, game = only_run(tmp_path), app.trainer.game
    wait_for(lambda: app.latest.epoch >= 30)
    app.reset()
    wait_for(lambda: json.loads((first / CONFIG).read_text())["status"] == "stopped")
    wait_for(lambda: app.trainer.game is not game and app.latest.epoch == 0)  # the new game, recorded
    assert (only_new(tmp_path, first) / CONFIG).exists()
    return first


def test_a_game_is_recorded_as_a_run_folder(app, tmp_path):
    run_dir = only_run(tmp_path)
    config = json.loads((run_dir / CONFIG).read_text())
    assert config["instance"] == "small" and config["status"] == "running" and config["algo"] == "gf-dueling"
    wait_for(lambda: history_rows(run_dir) >= 5)
    rows = history_rows(run_dir)
    wait_for(lambda: history_rows(run_dir) > rows)  # it grows while the game trains


def test_resume_selected_continues_from_the_checkpoint(app, tmp_path):
    first = stopped_run(app, tmp_path)
    checkpoint_epoch = json.loads((first / CONFIG).read_text())["checkpoint_epoch"]
    assert checkpoint_epoch >= 30
    panel = app.panel
    panel.runs.refresh_button.value = True  # a click
    assert first.name in panel.runs.table.content and "stopped" in panel.runs.table.content
    assert set(panel.runs.run_choice.options) == {first.name, only_new(tmp_path, first).name}
    panel.runs.run_choice.value = only_new(
        tmp_path, first
    ).name  # the new game's run is running: not resumable
    assert panel.runs.resume_selected.disabled
    panel.runs.run_choice.value = first.name
    assert not panel.runs.resume_selected.disabled
    rows, old = history_rows(first), app.trainer.game
    panel.runs.resume_selected.value = True
    assert "Resuming" in panel.runs.message.content, panel.runs.message.content
    resumed = wait_for(lambda: app.trainer.game if app.trainer.game is not old else None)
    assert resumed.epoch >= checkpoint_epoch  # it starts at the checkpoint's epoch, not at 0
    wait_for(lambda: app.latest.epoch > checkpoint_epoch and app.latest.history.n == app.latest.epoch)
    assert json.loads((first / CONFIG).read_text())["status"] == "running"
    assert json.loads((first / CONFIG).read_text())["resumed"][-1]["epoch"] == checkpoint_epoch
    wait_for(lambda: history_rows(first) > rows)  # it records on into the same folder
    assert app.settings.resume_from is None  # Reset now builds a fresh game from the run's settings


def only_new(root, old):
    (new,) = [d for d in root.iterdir() if d.is_dir() and d != old]
    return new


def test_a_run_that_cannot_resume_is_refused_and_the_game_runs_on(app, tmp_path):
    first = stopped_run(app, tmp_path)
    panel = app.panel
    panel.runs.refresh_button.value = True
    panel.runs.run_choice.value = first.name
    game = app.trainer.game
    app.start()
    (first / CHECKPOINT).unlink()  # gone between the listing and the click
    panel.runs.resume_selected.value = True
    assert "no checkpoint" in panel.runs.message.content
    shutil.rmtree(first)
    panel.runs.resume_selected.value = True
    # refused by name, or, when the drawing loop has refreshed the listing meanwhile, as no longer listed
    message = panel.runs.message.content
    assert "no such run folder" in message or "no run selected" in message, message
    with pytest.raises(ValueError, match="not a run folder"):
        app.resume_run(tmp_path)
    time.sleep(0.3)
    epoch = app.latest.epoch
    assert app.trainer.game is game and not app.latest.done
    wait_for(lambda: app.latest.epoch > epoch)  # still training


def test_a_selected_run_that_leaves_the_listing_is_not_swapped_for_another(app, tmp_path):
    first = stopped_run(app, tmp_path)
    running = only_new(tmp_path, first)
    shutil.copytree(first, tmp_path / "another-stopped-run")  # a second resumable run
    panel = app.panel
    panel.runs.refresh_button.value = True
    panel.runs.run_choice.value = first.name
    assert not panel.runs.resume_selected.disabled
    shutil.rmtree(first)
    panel.runs.refresh_button.value = True  # the listing no longer has the selected run
    assert panel.runs.run_choice.value == NO_SELECTION
    assert panel.runs.resume_selected.disabled
    assert f"{first.name} is no longer in the runs folder" in panel.runs.message.content
    assert set(panel.runs.run_choice.options) == {NO_SELECTION, running.name, "another-stopped-run"}
    game = app.trainer.game
    panel.runs.resume_selected.value = True  # a click that raced the disabling resumes nothing
    assert "no run selected" in panel.runs.message.content and app.trainer.game is game
    panel.runs.run_choice.value = "another-stopped-run"  # the user picks one
    assert not panel.runs.resume_selected.disabled
    panel.runs.refresh_button.value = True
    assert panel.runs.run_choice.value == "another-stopped-run"
    assert set(panel.runs.run_choice.options) == {running.name, "another-stopped-run"}


def test_a_selected_run_pushed_off_the_list_is_unselected_and_named(app, tmp_path):
    first = stopped_run(app, tmp_path)
    panel = app.panel
    panel.runs.refresh_button.value = True
    panel.runs.run_choice.value = first.name
    panel.runs.refresh([r for r in app.runs() if r.name != first.name])  # newer runs filled the list
    assert panel.runs.run_choice.value == NO_SELECTION and panel.runs.resume_selected.disabled
    assert f"{first.name} is no longer listed (the list shows the 1 most recent" in panel.runs.message.content
    panel.runs.refresh_button.value = True  # listed again: the user may pick it
    panel.runs.run_choice.value = first.name
    assert not panel.runs.resume_selected.disabled


def test_no_runs_root_records_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=50, rounds=1),
            autostart=False,
            baseline_time_limit_s=0.2,
        )
    )
    try:
        assert a.trainer.wait_ready(30)
        assert a.runs() == [] and list(tmp_path.iterdir()) == []
        assert "Recording is off" in a.panel.runs.table.content
    finally:
        a.close()
