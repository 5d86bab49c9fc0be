"""A checkpoint is complete: a game restored from it continues exactly as the original does."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.game.events import HISTORY_FIELDS, SetEpsilonGrowth, SetLearningRate
from core.game.game import StackelbergGame
from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from core.runs.checkpoint import (
    checkpoint_epoch,
    game_state,
    load_checkpoint,
    restore_game,
    save_checkpoint,
)

WALL_CLOCK = {"saved_at", "_wall", "wall_s"}


def tiny_game(algo: str = "gf-dueling", seed: int = 3) -> StackelbergGame:
    scenario = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(seed))
    # Small enough to run in seconds, with CHP phases that end by convergence (so the window matters).
    params = GameParams(
        nop_epochs=240, rounds=3, chp_max_epochs=60, chp_patience=5, tolerance=0.01, nop_parallel_tours=8
    )
    return StackelbergGame(scenario, algo, seed, game=params)


def rows(game: StackelbergGame) -> np.ndarray:
    """(epochs, fields) history without the wall clock."""
    view = game.history.view()
    return np.column_stack([view.column(f) for f in HISTORY_FIELDS if f != "wall_s"])


def plain_attributes(game: StackelbergGame) -> dict:
    """Every plain-data attribute of the game, its learners, their environment and schedules, found by
    ``vars`` (independently of the classes' ``state_dict``: state a class forgets to save shows up)."""
    objects = {
        "game": game,
        "chp": game.chp,
        "nop": game.nop,
        "env": game.nop.env,
        "eps_chp": game.eps_chp,
        "eps_nop": game.eps_nop,
        "chp_memory": game.chp and game.chp.memory,
        "nop_memory": game.nop.memory,
    }
    plain = (bool, int, float, str, tuple, list, np.ndarray, np.generic, type(None))
    out = {}
    for label, obj in objects.items():
        if obj is None:
            continue
        for name, value in vars(obj).items():
            if isinstance(value, plain) and name not in ("_t0", "_rate", "_wall"):
                out[f"{label}.{name}"] = value
    out["rng"] = game.rng.bit_generator.state
    for label in ("chp", "nop"):
        agent = getattr(game, label)
        if agent is not None:
            for part in ("online", "target", "optimizer"):
                out[f"{label}.{part}"] = getattr(agent, part).state_dict()
    return out


def assert_same(a, b, path: str = "state") -> None:
    """Recursive equality of two packed states; nan equals nan; wall-clock entries are skipped."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            if k not in WALL_CLOCK:
                assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and a.shape == b.shape, path
        assert torch.equal(a, b) or (
            a.is_floating_point()
            and torch.equal(a.isnan(), b.isnan())
            and torch.equal(a.nan_to_num(), b.nan_to_num())
        ), path
    elif isinstance(a, (np.ndarray, np.generic)):
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), path
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


CHECKPOINT_MOMENTS = {
    # Where to checkpoint: conditions, not step counts, so that tuning the game does not move them.
    "first CHP phase, learning": lambda g: g.phase == "CHP" and g.chp.learn_steps > 0,
    "second CHP phase": lambda g: g.round >= 1 and g.phase == "CHP" and g._phase_epochs >= 2,
    "a later NOP phase": lambda g: g.round >= 1 and g.phase == "NOP" and g._phase_epochs >= 8,
    "baseline NOP phase": lambda g: g.nop.learn_steps > 0,
}


def run_until(game: StackelbergGame, moment: str) -> None:
    condition = CHECKPOINT_MOMENTS[moment]
    while not condition(game):
        assert game.step(), f"the game ended before {moment!r}"


@pytest.mark.parametrize(
    "algo, moment",
    [
        ("gf-dueling", "first CHP phase, learning"),
        ("gf-dueling", "second CHP phase"),  # the state differs from a fresh game's everywhere
        ("gf-dqn", "a later NOP phase"),
        ("dueling", "baseline NOP phase"),
    ],
)
@pytest.mark.slow
def test_restored_game_continues_exactly(tmp_path, algo, moment):
    game = tiny_game(algo)
    run_until(game, moment)
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, game_state(game))

    a = game.run(max_epochs=25)  # the original goes on
    restored = restore_game(load_checkpoint(path))
    assert restored.epoch == checkpoint_epoch(load_checkpoint(path))
    b = restored.run(max_epochs=25)

    assert a.epochs == b.epochs > checkpoint_epoch(load_checkpoint(path))
    np.testing.assert_array_equal(rows(game), rows(restored))
    assert a.tour_length == b.tour_length
    np.testing.assert_array_equal(a.heads, b.heads)
    np.testing.assert_array_equal(a.order, b.order)
    assert_same(game_state(game), game_state(restored))
    assert_same(plain_attributes(game), plain_attributes(restored))


def test_restored_game_keeps_changed_settings(tmp_path):
    """Commands applied before the checkpoint (learning rate, epsilon growth) survive it."""
    game = tiny_game()
    game.post(SetLearningRate("NOP", 0.002))
    game.post(SetEpsilonGrowth("CHP", 1.001))
    game.run(max_epochs=5)
    save_checkpoint(tmp_path / "c.pt", game_state(game))
    restored = restore_game(load_checkpoint(tmp_path / "c.pt"))
    assert restored.nop.optimizer.param_groups[0]["lr"] == 0.002
    assert restored.nop.params.learning_rate == 0.002
    assert restored.eps_chp.growth == 1.001
    game.run(max_epochs=30)
    restored.run(max_epochs=30)
    np.testing.assert_array_equal(rows(game), rows(restored))


@pytest.mark.slow
def test_finished_game_round_trips(tmp_path):
    game = tiny_game("dqn")
    result = game.run()
    assert game.done
    save_checkpoint(tmp_path / "c.pt", game_state(game))
    restored = restore_game(load_checkpoint(tmp_path / "c.pt"))
    assert restored.done and not restored.step()
    assert restored.result().tour_length == result.tour_length
    assert len(restored.history) == result.epochs


def test_a_foreign_or_torn_file_is_refused(tmp_path):
    torch.save({"hello": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a game checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    game = tiny_game()
    save_checkpoint(tmp_path / "c.pt", game_state(game))
    data = (tmp_path / "c.pt").read_bytes()
    (tmp_path / "torn.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "torn.pt")
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")


def test_an_older_checkpoint_is_refused_in_one_line(tmp_path):
    state = game_state(tiny_game())
    for version, word in ((2, "an older"), (99, "another")):
        torch.save({**state, "version": version}, tmp_path / "old.pt")
        with pytest.raises(ValueError) as info:
            load_checkpoint(tmp_path / "old.pt")
        message = str(info.value)
        assert f"checkpoint version {version} was written by {word} version" in message
        assert "reads version 3" in message and "\n" not in message
