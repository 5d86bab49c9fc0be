"""The algorithm registry: one list that the game, the CLI, the experiments and the dashboard read."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from core.algorithms import ALGORITHM_LABELS, ALGORITHMS, GAME_ALGORITHMS, RL_ALGORITHMS, algorithm
from core.experiments.protocol import TABLES, train_job
from core.game.game import StackelbergGame
from core.model.params import GameParams, attention_nop_defaults, chp_defaults, nop_defaults

REPO = Path(__file__).resolve().parents[1]
PAPER_ALGORITHMS = ("gf-dqn", "gf-dueling", "dqn", "dueling")


def test_the_paper_algorithms():
    assert tuple(a for a in RL_ALGORITHMS if algorithm(a).nop == "dqn") == PAPER_ALGORITHMS
    assert (*PAPER_ALGORITHMS, "gf-attention") == RL_ALGORITHMS
    assert tuple(ALGORITHMS) == (*RL_ALGORITHMS, "attention", "reference")
    assert algorithm("attention").kind == "zero-shot" and not algorithm("attention").is_rl
    assert ALGORITHM_LABELS["gf-dueling"] == "G-F Dueling" and ALGORITHM_LABELS["dqn"] == "DQN"
    assert all(algorithm(a).plays_chp for a in GAME_ALGORITHMS)
    assert not algorithm("reference").is_rl
    for protocol in TABLES.values():
        assert algorithm(protocol.method).plays_chp and not algorithm(protocol.baseline).plays_chp
        assert algorithm(protocol.method).dueling == algorithm(protocol.baseline).dueling


def test_attention_defaults():
    a = algorithm("gf-attention")
    assert a.plays_chp and a.dueling and a.nop == "attention"
    assert a.nop_defaults() == attention_nop_defaults()
    assert a.chp_defaults() == dataclasses.replace(chp_defaults(True), batch_size=128)  # Model note 28


def test_game_defaults_per_algorithm():
    """gf-attention's CHP phases are short (Model note 28) and its learners alone look ahead by the NOP's
    reply (Model note 29); the paper's algorithms keep GameParams()."""
    for name in PAPER_ALGORITHMS:
        assert algorithm(name).game_params() == GameParams()
    short = algorithm("gf-attention").game_params()
    assert (short.chp_patience, short.chp_max_epochs) == (20, 50)
    assert short == GameParams(chp_patience=20, chp_max_epochs=50)
    # The learners alone keep longer phases and look ahead; explicit changes win over the algorithm's own.
    alone = algorithm("gf-attention").game_params(local_search=False)
    assert alone == GameParams(chp_patience=20, chp_max_epochs=100, reply_lookahead=4, local_search=False)
    assert algorithm("gf-attention").game_params(local_search=False, reply_lookahead=0).reply_lookahead == 0
    mine = algorithm("gf-attention").game_params(chp_patience=7, chp_max_epochs=30)
    assert (mine.chp_patience, mine.chp_max_epochs, mine.local_search) == (7, 30, True)


def test_the_game_and_the_cli_apply_the_algorithm_game_defaults(monkeypatch):
    from core.cli import main
    from core.cli import solve as cli_solve
    from core.model.scenario import paper_scenario

    s = paper_scenario(0)
    assert StackelbergGame(s, "gf-attention").params.chp_max_epochs == 50
    assert StackelbergGame(s, "gf-attention").chp_params.batch_size == 128
    assert StackelbergGame(s, "gf-dueling").chp_params == chp_defaults(True)
    assert StackelbergGame(s, "gf-dueling").params == GameParams()
    # A game given its own parameters plays exactly those.
    assert StackelbergGame(s, "gf-attention", game=GameParams()).params == GameParams()
    seen = {}

    def fake_solve(scenario, algo, seed, **kw):
        seen[algo] = kw["game"]
        raise SystemExit(0)

    monkeypatch.setattr(cli_solve, "solve", fake_solve)
    for algo in ("gf-attention", "gf-dueling"):
        with pytest.raises(SystemExit):
            main(["solve", "paper", "--algo", algo, "--quiet", "--no-local-search"])
    assert seen["gf-attention"] == GameParams(
        chp_patience=20, chp_max_epochs=100, reply_lookahead=4, local_search=False
    )
    assert seen["gf-dueling"] == GameParams(local_search=False)
    with pytest.raises(SystemExit):
        main(["solve", "paper", "--algo", "gf-attention", "--quiet"])
    assert seen["gf-attention"] == GameParams(chp_patience=20, chp_max_epochs=50)


@pytest.mark.parametrize("name", PAPER_ALGORITHMS)
def test_table1_defaults(name):
    a = algorithm(name)
    assert a.nop_defaults() == nop_defaults(a.dueling)
    assert a.chp_defaults() == (chp_defaults(a.dueling) if a.plays_chp else None)
    assert a.nop_defaults().learning_rate == (0.01 if a.dueling else 0.004)  # Table 1


@pytest.mark.parametrize("name", PAPER_ALGORITHMS)  # gf-attention: tests/agents/test_attention_nop.py
def test_the_game_follows_the_registry(tiny_scenario, name):
    a = algorithm(name)
    g = StackelbergGame(tiny_scenario, name, 0, game=GameParams(nop_epochs=16, rounds=1))
    assert g.plays_chp == a.plays_chp and (g.chp is not None) == a.plays_chp
    assert g.nop_params == a.nop_defaults() and g.nop.online.dueling == a.dueling
    job = train_job(None, name, 0, None, GameParams(), None)
    assert (job.learning_rate_chp is not None) == a.plays_chp


def test_unknown_names_are_refused_in_one_line(tiny_scenario):
    with pytest.raises(
        ValueError, match="algo must be one of gf-dqn, gf-dueling, dqn, dueling, gf-attention, got 'ppo'"
    ):
        StackelbergGame(tiny_scenario, "ppo")
    with pytest.raises(ValueError, match="got 'reference'"):
        StackelbergGame(tiny_scenario, "reference")
    with pytest.raises(
        ValueError, match="one of gf-dqn, gf-dueling, dqn, dueling, gf-attention, attention, reference"
    ):
        algorithm("ppo")


@pytest.mark.slow
def test_cli_and_dashboard_offer_the_registry():
    help_text = subprocess.run(
        [sys.executable, "-m", "core", "solve", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout
    assert "{" + ",".join(ALGORITHMS) + "}" in help_text.replace("\n", "").replace(" ", "")
    dash = subprocess.run(
        [sys.executable, "run_dashboard.py", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60
    ).stdout
    assert "{" + ",".join(GAME_ALGORITHMS) + "}" in dash.replace("\n", "").replace(" ", "")
