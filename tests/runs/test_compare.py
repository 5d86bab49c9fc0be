"""Comparing recorded runs: each run's curve and best route read back, the settings that differ, refusals.

The runs are real: tiny games recorded by ``RunRecorder`` into ``tmp_path``.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from core.model.params import AgentParams
from core.runs.compare import differing_settings, load_run, load_runs, run_settings
from core.runs.recorder import BEST, CONFIG, HISTORY, RunError
from tests.helpers import record_tiny_run as record


def history_column(run_dir: Path, name: str) -> list:
    return [json.loads(line)[name] for line in (run_dir / HISTORY).read_text().splitlines()]


def test_each_run_brings_its_own_curve_and_best_route(tmp_path):
    (a, game_a), (b, game_b) = record(tmp_path, 1), record(tmp_path, 2)
    runs = load_runs([a, b])
    assert [r.name for r in runs] == ["gf-dueling-seed1", "gf-dueling-seed2"]
    for run, folder, game in zip(runs, (a, b), (game_a, game_b)):
        assert run.epochs.tolist() == list(range(1, game.epoch + 1))
        assert run.best_energy_j.tolist() == pytest.approx(history_column(folder, "best_energy_j"))
        best = json.loads((folder / BEST).read_text())
        assert run.best_energy_j[-1] == pytest.approx(best["energy_j"])  # the curve ends at the best route
        assert run.best_route_energy_j == best["energy_j"]
        np.testing.assert_array_equal(run.heads, game.best_heads)
        np.testing.assert_array_equal(run.order, game.best_order)
        assert run.scenario.num_clusters == 6


def test_only_the_settings_that_differ_are_listed(tmp_path):
    nop = dataclasses.replace(AgentParams(learning_rate=0.01), learning_rate=0.003, dueling=True)
    (a, _), (b, _) = record(tmp_path, 1), record(tmp_path, 2, nop=nop)
    runs = load_runs([a, b])
    diffs = {d.setting: d.values for d in differing_settings(runs)}
    assert diffs["seed"] == (1, 2)
    assert diffs["nop.learning_rate"][1] == 0.003 and diffs["nop.learning_rate"][0] != 0.003
    assert not {"algo", "scenario", "scenario.layout", "uav.speed_mps", "game.nop_epochs"} & set(diffs)
    copy = tmp_path / "copy-of-seed1"
    shutil.copytree(a, copy)
    assert differing_settings(load_runs([a, copy])) == []  # the same run twice under two names


def test_another_scenario_and_a_baseline_without_chp_differ_there(tmp_path):
    (a, _), (b, _) = record(tmp_path, 1), record(tmp_path, 1, scenario_seed=7, algo="dueling")
    diffs = {d.setting: d.values for d in differing_settings(load_runs([a, b]))}
    assert diffs["algo"] == ("gf-dueling", "dueling")
    assert "scenario.layout" in diffs and "seed" not in diffs and "scenario" not in diffs
    assert diffs["chp.learning_rate"][1] is None and diffs["chp.learning_rate"][0] is not None
    assert run_settings(json.loads((b / CONFIG).read_text()))["chp.learning_rate"] is None


def test_a_choice_of_fewer_than_two_or_more_than_four_is_refused(tmp_path):
    (a, _) = record(tmp_path, 1)
    for i in range(2, 5):
        shutil.copytree(a, tmp_path / f"copy{i}")
    with pytest.raises(RunError, match=r"^choose 2 to 4 runs to compare \(1 run chosen\)$"):
        load_runs([a])
    with pytest.raises(RunError, match=r"\(no run chosen\)"):
        load_runs([])
    with pytest.raises(RunError, match=r"\(5 chosen\)"):
        load_runs([a, *(tmp_path / f"copy{i}" for i in range(2, 5)), tmp_path / "copy2"])
    with pytest.raises(RunError, match="copy2: chosen twice"):
        load_runs([a, tmp_path / "copy2", tmp_path / "copy2"])
    assert len(load_runs([a, *(tmp_path / f"copy{i}" for i in range(2, 5))])) == 4


def test_an_unreadable_or_half_written_run_is_named(tmp_path):
    (a, _) = record(tmp_path, 1)
    cases = {
        "no-best": (lambda d: (d / BEST).unlink(), "no best route recorded yet"),
        "torn-best": (lambda d: (d / BEST).write_text('{"instance": "ti'), f"{BEST} is unreadable"),
        "no-config": (lambda d: (d / CONFIG).unlink(), "not a run folder"),
        "bad-config": (lambda d: (d / CONFIG).write_text("{"), f"{CONFIG}: unreadable"),
        "no-rows": (lambda d: (d / HISTORY).write_text(""), "no epochs recorded yet"),
        "foreign-best": (lambda d: (d / BEST).write_text('{"heads": []}'), "not a solver result"),
    }
    for name, (spoil, reason) in cases.items():
        folder = tmp_path / name
        shutil.copytree(a, folder)
        spoil(folder)
        with pytest.raises(RunError) as caught:
            load_runs([a, folder])
        message = str(caught.value)
        assert message.startswith(f"{name}: cannot compare it, ") and reason in message, message
        assert "\n" not in message and str(tmp_path) not in message
    with pytest.raises(RunError, match="^gone: cannot compare it, no such run folder$"):
        load_run(tmp_path / "gone")
