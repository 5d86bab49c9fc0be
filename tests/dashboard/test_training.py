"""The training thread: owns the game, applies posted commands, survives errors, rebuilds on reset."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from core.game.events import Pause, Resume, SetLearningRate, SetUavParams
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from dashboard.training import GameSettings, TrainingThread, lower_thread_priority
from tests.helpers import wait_for


@pytest.fixture
def settings():
    s = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    return GameSettings(scenario=s, algo="gf-dueling", seed=0, game=GameParams(nop_epochs=200, rounds=2))


@pytest.fixture
def trainer(settings):
    t = TrainingThread(settings, autostart=False)
    assert t.wait_ready(30)
    yield t
    t.close()
    assert not t.alive


def test_waits_for_start_then_trains(trainer):
    snap = trainer.latest
    assert snap is not None and snap.paused and snap.epoch == 0
    time.sleep(0.3)
    assert trainer.latest.epoch == 0
    trainer.start()
    wait_for(lambda: trainer.latest.epoch >= 20)


def test_pause_stops_the_epoch_counter_and_resume_continues(trainer):
    trainer.start()
    wait_for(lambda: trainer.latest.epoch >= 5)
    trainer.post(Pause())
    wait_for(lambda: trainer.latest.paused)
    time.sleep(0.3)  # the game finishes the epoch it had begun when it applied Pause
    stopped = trainer.latest.epoch
    time.sleep(0.5)
    assert trainer.latest.epoch == stopped
    trainer.post(Resume())
    wait_for(lambda: trainer.latest.epoch > stopped)


@pytest.mark.slow
def test_commands_apply_while_paused_and_after_the_game_ended(trainer):
    trainer.post(SetLearningRate("NOP", 0.0004))
    wait_for(lambda: trainer.latest.learning_rate_nop == 0.0004)
    assert trainer.game.nop.optimizer.param_groups[0]["lr"] == 0.0004
    trainer.start()
    wait_for(lambda: trainer.latest.done, timeout=60)
    before = trainer.latest.best_energy_j
    trainer.post(SetUavParams(UavParams(mass_kg=4.0)))
    wait_for(lambda: trainer.latest.uav.mass_kg == 4.0)
    assert trainer.latest.best_energy_j > before


def test_an_exception_stops_the_game_is_reported_and_reset_recovers(trainer, settings):
    trainer.start()
    wait_for(lambda: trainer.latest.epoch >= 3)
    game = trainer.game

    def broken_step():
        raise RuntimeError("simulated failure in the training loop")

    game.step = broken_step  # the next epoch of run() raises
    snap = wait_for(lambda: trainer.latest if trainer.latest.error else None)
    assert "simulated failure" in snap.error and snap.done
    assert trainer.alive  # the thread itself survives
    trainer.reset(settings, autostart=True)
    wait_for(lambda: trainer.game is not game and trainer.latest.epoch >= 3 and not trainer.latest.error)


def test_reset_replaces_a_running_game_and_ignores_its_late_snapshots(trainer, settings):
    trainer.start()
    wait_for(lambda: trainer.latest.epoch >= 5)
    old = trainer.game
    trainer.reset(settings, autostart=False)
    wait_for(lambda: trainer.game is not old)
    time.sleep(0.3)
    snap = trainer.latest
    assert snap.epoch == 0 and snap.paused  # nothing from the old game leaked in
    assert old.done


def test_a_bad_reset_is_reported_without_killing_the_thread(trainer, settings):
    import dataclasses

    trainer.reset(dataclasses.replace(settings, algo="no-such-algorithm"))
    wait_for(lambda: trainer.build_error)
    assert "no-such-algorithm" in trainer.build_error
    trainer.reset(settings, autostart=True)
    wait_for(lambda: trainer.build_error is None and trainer.latest.epoch >= 2)


def thread_nice(native_id: int) -> int:
    """A thread's nice value, from /proc (field 19 of its stat line, after the parenthesised name)."""
    stat = Path(f"/proc/self/task/{native_id}/stat").read_text()
    return int(stat.rsplit(")", 1)[1].split()[16])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a thread's own nice value is Linux's")
def test_the_training_thread_yields_the_cpu_by_its_nice_increment_and_nothing_else_does(settings):
    """run_dashboard.py's --training-nice: the training thread alone runs at the lower priority (the server's
    threads, which answer the page, keep the process's), and 0 leaves it as it was."""
    base = thread_nice(threading.get_native_id())
    t = TrainingThread(settings, autostart=False, nice=3)
    plain = TrainingThread(settings, autostart=False)
    try:
        assert t.wait_ready(30) and plain.wait_ready(30)
        assert thread_nice(t._thread.native_id) == min(19, base + 3)
        assert thread_nice(plain._thread.native_id) == base
        assert thread_nice(threading.get_native_id()) == base
    finally:
        t.close()
        plain.close()
    assert lower_thread_priority(0) is False


@pytest.mark.slow
def test_play_on_trains_a_finished_game_again_and_records_it_in_a_new_run_folder(tmp_path):
    """A finished game plays on at full speed (the thread runs it again, not one epoch per wake-up), the
    finished run's folder stays as it ended, and the rest goes into a new folder with the whole game."""
    from core.game.events import PlayOn
    from core.runs.catalogue import list_runs
    from core.runs.resume import read_history

    s = generate_scenario(ScenarioParams(num_sensors=30, num_clusters=6), np.random.default_rng(0))
    game = GameParams(nop_epochs=32, rounds=2, chp_max_epochs=10, chp_patience=5, nop_parallel_tours=8)
    t = TrainingThread(GameSettings(scenario=s, game=game), autostart=True, runs_root=tmp_path)
    try:
        assert t.wait_ready(30)
        wait_for(lambda: t.latest.done, timeout=120)
        first = t.latest
        wait_for(lambda: [r.status for r in list_runs(tmp_path)] == ["finished"])
        t.post(PlayOn())
        wait_for(lambda: not t.latest.done and t.latest.nop_epoch_budget == 48)
        wait_for(lambda: t.latest.done, timeout=120)
        assert t.latest.nop_epochs == 48 and t.latest.epoch > first.epoch
        both = ["finished", "finished"]
        wait_for(lambda: sorted(r.status for r in list_runs(tmp_path)) == both, timeout=30)
        runs = sorted(list_runs(tmp_path), key=lambda r: r.epochs)
        assert [r.epochs for r in runs] == [first.epoch, t.latest.epoch]
        assert len(read_history(runs[1].path)["epoch"]) == t.latest.epoch  # the whole game, from epoch 1
    finally:
        t.close()
