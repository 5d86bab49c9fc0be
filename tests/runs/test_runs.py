"""Recorded runs: the run folder, history repair, resuming (in process and after a real SIGKILL), listing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from core.cli import main
from core.game.events import HISTORY_FIELDS, Stop, route_energy
from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import Scenario, generate_scenario
from core.results import RouteResult
from core.runs.catalogue import list_runs, run_info
from core.runs.checkpoint import load_checkpoint, restore_game
from core.runs.recorder import BEST, CHECKPOINT, CONFIG, HISTORY, RunError, RunRecorder
from core.runs.resume import read_config, read_history, repair_history, resume_run

REPO = Path(__file__).resolve().parents[2]


def tiny_scenario(seed: int = 5) -> Scenario:
    return generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(seed))


def tiny_game(algo: str = "gf-dueling", seed: int = 5) -> StackelbergGame:
    params = GameParams(
        nop_epochs=160, rounds=2, chp_max_epochs=40, chp_patience=5, tolerance=0.01, nop_parallel_tours=8
    )
    return StackelbergGame(tiny_scenario(seed), algo, seed, game=params)


def columns(game: StackelbergGame) -> dict[str, np.ndarray]:
    view = game.history.view()
    return {name: np.array(view.column(name)) for name in HISTORY_FIELDS}


def simulate_kill(recorder: RunRecorder) -> None:
    """What SIGKILL leaves: whatever was written, no final status, the lock dropped by the OS."""
    from core.runs.recorder import release_lock

    recorder.wait()
    recorder.closed = True
    recorder._writer.close()
    recorder._file.close()
    release_lock(recorder._lock)


def history_lines(run_dir: Path) -> list[dict]:
    text = (run_dir / HISTORY).read_text()
    assert text == "" or text.endswith("\n"), "torn last line"
    return [json.loads(line) for line in text.splitlines()]


# ---------------------------------------------------------------------------------------------- the folder


@pytest.mark.slow
def test_recorder_writes_the_run_folder(tmp_path):
    game = tiny_game()
    with RunRecorder.create(tmp_path / "runs", game, instance="tiny", checkpoint_every=50) as recorder:
        result = game.run()
    run = recorder.run_dir
    assert run.parent == tmp_path / "runs" and run.name.endswith("-gf-dueling-seed5")
    config = read_config(run)
    assert config["status"] == "finished" and config["checkpoint_epoch"] == result.epochs
    assert config["algo"] == "gf-dueling" and config["seed"] == 5 and config["instance"] == "tiny"
    assert Scenario.from_dict(config["scenario"]).num_clusters == 8
    assert config["game"]["nop_epochs"] == 160

    rows = history_lines(run)
    assert [r["epoch"] for r in rows] == list(range(1, result.epochs + 1))
    hist, expect = read_history(run), columns(game)
    for name in HISTORY_FIELDS:  # exact floats; nan (null in the file) where the game has nan
        np.testing.assert_array_equal(hist[name], expect[name])
    # The best route's energy over its sorties: eq (1) while it fits one battery, more when it is split.
    one_flight = route_energy(game.scenario, game.uav, expect["best_tour_length"])
    fits = one_flight <= game.uav.usable_energy_j
    assert fits[-1] and not fits.all()  # this game's first best routes need two sorties
    np.testing.assert_allclose(hist["best_energy_j"][fits], one_flight[fits])
    assert np.all(hist["best_energy_j"][~fits] > one_flight[~fits])

    best = json.loads((run / BEST).read_text())
    assert best["tour_length"] == result.tour_length and best["energy_j"] == result.energy_j
    from core.missions.routes import load_result

    load_result(run / BEST)  # the exporters read it like a `solve --out` result

    restored = restore_game(load_checkpoint(run / CHECKPOINT))
    assert restored.done and restored.epoch == result.epochs and restored.best_length == result.tour_length


def test_history_best_energy_is_the_split_energy_the_game_optimises(tmp_path):
    """With a battery the route does not fit, best_energy_j is the sorties' energy, as in the result."""
    from core.model.params import UavParams

    scenario = tiny_scenario()
    params = GameParams(
        nop_epochs=80, rounds=1, chp_max_epochs=20, chp_patience=5, tolerance=0.01, nop_parallel_tours=8
    )
    one = float(
        route_energy(scenario, UavParams(), scenario.tour_length(scenario.central_nodes, np.arange(8)))
    )
    uav = UavParams(battery_wh=0.4 * one / 3600 / 0.8)  # the usable battery: 40 % of a central-node tour
    game = StackelbergGame(scenario, "gf-dueling", 5, uav=uav, game=params)
    with RunRecorder.create(tmp_path, game, checkpoint_every=10_000) as recorder:
        game.run()
    result = RouteResult.from_game(game)
    assert len(result.sorties) >= 2
    hist = read_history(recorder.run_dir)
    one_flight = route_energy(scenario, uav, hist["best_tour_length"])
    assert hist["best_energy_j"][-1] == pytest.approx(result.energy_j, rel=1e-12)
    assert np.all(hist["best_energy_j"] > one_flight)  # every best route needed sorties: more than eq (1)
    np.testing.assert_array_equal(hist["best_energy_j"], columns(game)["best_energy_j"])
    # Monotone: the game keeps its best by cost, which here is that energy.
    assert np.all(np.diff(hist["best_energy_j"]) <= 1e-9)


def test_history_rows_are_batched_not_written_per_epoch(tmp_path):
    game = tiny_game()
    recorder = RunRecorder.create(
        tmp_path, game, checkpoint_every=10_000, flush_interval_s=3600, flush_rows=50
    )
    while game.epoch < 30:
        game.step()
    recorder.wait()
    assert history_lines(recorder.run_dir) == []  # nothing yet: fewer rows than a batch
    while game.epoch < 60:
        game.step()
    recorder.wait()
    assert 50 <= len(history_lines(recorder.run_dir)) < game.epoch  # one batch
    recorder.close()
    assert len(history_lines(recorder.run_dir)) == game.epoch
    assert read_config(recorder.run_dir)["status"] == "stopped"  # closed before the game ended


# ---------------------------------------------------------------------------------------------- repair


def test_a_torn_last_line_is_cut(tmp_path):
    game = tiny_game("dqn")
    with RunRecorder.create(tmp_path, game) as recorder:
        game.run(max_epochs=5)
    path = recorder.run_dir / HISTORY
    n = game.epoch
    good = path.read_bytes()
    path.write_bytes(good + b'{"epoch":%d,"round":0,"tour_le' % (n + 1))  # a write cut by the kill
    with pytest.raises(json.JSONDecodeError):
        [json.loads(line) for line in path.read_text().splitlines()]
    assert len(read_history(recorder.run_dir)["epoch"]) == n  # readers skip it
    assert repair_history(path) == n
    assert path.read_bytes() == good
    assert repair_history(path) == n  # idempotent


def test_repair_drops_rows_after_the_checkpoint_and_garbage(tmp_path):
    path = tmp_path / HISTORY
    lines = [json.dumps({"epoch": i, "best_tour_length": 10.0 - i}) + "\n" for i in range(1, 8)]
    path.write_text("".join(lines))
    assert repair_history(path, upto_epoch=4) == 4
    assert path.read_text() == "".join(lines[:4])
    path.write_text("".join(lines[:3]) + "\0\0\0\0\n" + "".join(lines[4:]))  # zeros after a power cut
    assert repair_history(path) == 3
    path.write_text(lines[0] + lines[2])  # a gap: epoch 3 cannot follow epoch 1
    assert repair_history(path) == 1


# ---------------------------------------------------------------------------------------------- resume


@pytest.mark.slow
def test_resumed_run_equals_an_uninterrupted_one(tmp_path):
    """Kill after a checkpoint (rows beyond it and a torn line on disk), resume: the history is continuous
    and row for row the one an uninterrupted game writes."""
    reference = tiny_game()
    reference.run()

    game = tiny_game()
    recorder = RunRecorder.create(tmp_path, game, checkpoint_every=25, flush_interval_s=0.0)
    game.run(max_epochs=35)
    simulate_kill(recorder)
    run = recorder.run_dir
    ckpt = read_config(run)["checkpoint_epoch"]
    rows_at_kill = len(history_lines(run))
    assert 0 < ckpt < rows_at_kill  # the kill loses the epochs after the checkpoint
    with open(run / HISTORY, "ab") as f:
        f.write(b'{"epoch":')

    resumed, recorder2 = resume_run(run)
    assert resumed.epoch == ckpt and len(history_lines(run)) == ckpt
    recorder2.wait()
    assert json.loads((run / BEST).read_text())["tour_length"] == resumed.best_length  # as of the checkpoint
    with recorder2:
        resumed.run()
    rows = history_lines(run)
    assert [r["epoch"] for r in rows] == list(range(1, reference.epoch + 1))
    hist, expect = read_history(run), columns(reference)
    for name in HISTORY_FIELDS:
        if name != "wall_s":
            np.testing.assert_array_equal(hist[name], expect[name], err_msg=name)
    assert np.all(np.diff(hist["wall_s"]) >= 0)  # the clock goes on from the checkpoint
    config = read_config(run)
    assert config["status"] == "finished" and config["resumed"][0]["epoch"] == ckpt
    assert json.loads((run / BEST).read_text())["tour_length"] == reference.best_length


@pytest.mark.slow
def test_a_stopped_run_trains_on_and_a_finished_one_stays_done(tmp_path):
    game = tiny_game("dueling")
    recorder = RunRecorder.create(tmp_path, game, checkpoint_every=10_000)
    game.run(max_epochs=3)
    game.post(Stop())
    game.run()
    assert game.done and recorder.closed and read_config(recorder.run_dir)["status"] == "stopped"
    stopped_at = game.epoch

    resumed, recorder2 = resume_run(recorder.run_dir)
    assert not resumed.done and resumed.epoch == stopped_at
    resumed.run()
    assert recorder2.closed and read_config(recorder.run_dir)["status"] == "finished"
    assert resumed.nop_epochs == resumed.params.nop_epochs

    again, recorder3 = resume_run(recorder.run_dir)
    assert again.done and recorder3.closed and not again.step()
    assert len(history_lines(recorder.run_dir)) == again.epoch


def test_a_failed_run_keeps_its_last_good_checkpoint(tmp_path):
    game = tiny_game("dqn")
    recorder = RunRecorder.create(tmp_path, game, checkpoint_every=20)
    game.run(max_epochs=4)
    ckpt = recorder.checkpoint_epoch
    game.fail("RuntimeError: boom")
    config = read_config(recorder.run_dir)
    assert config["status"] == "failed" and config["error"] == "RuntimeError: boom"
    assert config["checkpoint_epoch"] == ckpt < game.epoch
    resumed, rec = resume_run(recorder.run_dir)
    assert resumed.epoch == ckpt and resumed.error is None and not resumed.done
    rec.close()


def test_a_run_being_recorded_cannot_be_resumed(tmp_path):
    game = tiny_game("dqn")
    recorder = RunRecorder.create(tmp_path, game)
    with pytest.raises(RunError, match="is being recorded"):
        resume_run(recorder.run_dir)
    assert run_info(recorder.run_dir).status == "running"
    recorder.close()
    with pytest.raises(RunError, match="not a run folder"):
        resume_run(tmp_path)


# ---------------------------------------------------------------------------------------------- listing


@pytest.mark.slow
def test_list_runs_newest_first_with_status(tmp_path):
    done = tiny_game("dqn", seed=1)
    with RunRecorder.create(tmp_path, done, name="a-finished"):
        done.run()
    stopped = tiny_game("dqn", seed=2)
    with RunRecorder.create(tmp_path, stopped, name="b-stopped"):
        stopped.run(max_epochs=2)
    killed = tiny_game("dqn", seed=3)
    recorder = RunRecorder.create(tmp_path, killed, name="c-killed", flush_interval_s=0.0)
    killed.run(max_epochs=3)
    simulate_kill(recorder)
    (tmp_path / "not-a-run").mkdir()
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / CONFIG).write_text("{")

    runs = list_runs(tmp_path)
    assert [r.name for r in runs] == ["c-killed", "b-stopped", "a-finished"]
    by_name = {r.name: r for r in runs}
    assert by_name["a-finished"].status == "finished" and not by_name["a-finished"].resumable
    assert by_name["b-stopped"].status == "stopped" and by_name["b-stopped"].resumable
    assert by_name["c-killed"].status == "interrupted" and by_name["c-killed"].resumable
    assert by_name["c-killed"].epochs == killed.epoch and by_name["c-killed"].checkpoint_epoch == 0
    a = by_name["a-finished"]
    assert a.epochs == done.epoch and a.algo == "dqn" and a.seed == 1
    assert a.best_energy_j == pytest.approx(float(route_energy(done.scenario, done.uav, done.best_length)))
    assert [r.name for r in list_runs(tmp_path, limit=1)] == ["c-killed"]
    assert list_runs(tmp_path / "missing") == []


def test_cli_lists_runs_and_reports_errors_in_one_line(tmp_path, capsys):
    game = tiny_game("dqn")
    with RunRecorder.create(tmp_path, game, name="only"):
        game.run(max_epochs=2)
    assert main(["runs", str(tmp_path)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("only") and "stopped" in line and f"{game.epoch} epochs" in line
    assert main(["runs", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["resumable"] is True
    assert main(["resume", str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.strip().startswith("error: ")
    scenario = tmp_path / "tiny.json"
    tiny_scenario().save(scenario)
    assert main(["solve", str(scenario), "--algo", "reference", "--run-dir", str(tmp_path)]) == 2
    assert "needs an RL algorithm" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- SIGKILL


def _rows_and_checkpoint(run: Path) -> tuple[int, int]:
    try:
        ckpt = read_config(run)["checkpoint_epoch"] or 0
    except RunError:
        return 0, 0
    data = (run / HISTORY).read_bytes() if (run / HISTORY).exists() else b""
    return data.count(b"\n"), ckpt


@pytest.mark.slow
def test_kill_and_resume(tmp_path):
    """A real ``solve --run-dir`` is SIGKILLed after a checkpoint and resumed with ``python -m core resume``:
    the history file parses, its epochs run 1..N without gap or duplicate, the best energy never rises, and
    the final best is no worse than the best at the kill."""
    scenario = tmp_path / "tiny.json"
    tiny_scenario().save(scenario)
    root = tmp_path / "runs"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [
        sys.executable,
        "-m",
        "core",
        "solve",
        str(scenario),
        "--algo",
        "gf-dueling",
        "--epochs",
        "200",
        "--rounds",
        "2",
        "--run-dir",
        str(root),
        "--checkpoint-every",
        "20",
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, f"the run ended before the kill: {proc.stderr.read().decode()[-500:]}"
            assert time.monotonic() < deadline, "no checkpoint within 60 s"
            runs = list(root.glob("*/")) if root.exists() else []
            if runs:
                rows, ckpt = _rows_and_checkpoint(runs[0])
                if ckpt >= 40 and rows > ckpt:
                    break
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    run = runs[0]
    assert run_info(run).status == "interrupted"

    killed = history_lines(run)  # every line is JSON: the file is never corrupt
    assert [r["epoch"] for r in killed] == list(range(1, len(killed) + 1))
    best_at_kill = killed[-1]["best_energy_j"]
    ckpt_at_kill = load_checkpoint(run / CHECKPOINT)["game"]["epoch"]
    assert ckpt_at_kill >= 40

    out = tmp_path / "result.json"
    done = subprocess.run(
        [sys.executable, "-m", "core", "resume", str(run), "--out", str(out), "--quiet"],
        check=False,
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    rows = history_lines(run)
    epochs = [r["epoch"] for r in rows]
    assert epochs == list(range(1, len(rows) + 1))
    energy = np.array([r["best_energy_j"] for r in rows])
    assert np.all(np.diff(energy) <= 0)
    assert energy[-1] <= best_at_kill
    result = json.loads(out.read_text())
    assert result["epochs"] == len(rows) and result["energy_j"] == pytest.approx(energy[-1])
    assert result["energy_j"] <= best_at_kill
    assert json.loads((run / BEST).read_text())["energy_j"] == result["energy_j"]
    config = read_config(run)
    assert config["status"] == "finished" and config["resumed"][0]["epoch"] == ckpt_at_kill
    assert result["nop_epochs"] == 200
