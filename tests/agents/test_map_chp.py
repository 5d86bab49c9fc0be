"""The CHP that sees the map (Model note 35): its size, its features, its masks, its game and its resume."""

from __future__ import annotations

import copy
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from core.agents.map_chp import MAP_FEATURES, MapClusterHeadProcessor
from core.agents.schedule import AnnealedEpsilon
from core.algorithms import algorithm
from core.game.game import StackelbergGame
from core.model.params import GameParams, chp_defaults
from core.model.scenario import Scenario
from core.routing.localsearch import best_heads
from core.runs.checkpoint import game_state, restore_game
from tests.helpers import limbic_scenario


def _grid_scenario(clusters: int, per_cluster: int = 4, seed: int = 0, scale: float = 1.0, shift=(0.0, 0.0)):
    """``clusters`` clusters of ``per_cluster`` sensors along a strip, with a base; scaled, then shifted."""
    rng = np.random.default_rng(seed)
    centres = np.column_stack([np.arange(clusters) * 400.0, rng.uniform(0, 600, clusters)])
    cluster = np.repeat(np.arange(clusters), per_cluster)
    pos = centres[cluster] + rng.normal(0, 80, size=(len(cluster), 2))
    offset = np.asarray(shift, dtype=float)
    return Scenario(
        positions=pos * scale + offset,
        cluster=cluster,
        node_ids=np.arange(len(cluster)),
        cluster_ids=np.arange(clusters),
        base_station=np.array([-300.0, 300.0]) * scale + offset,
        flight_height_m=50.0 * scale,
    )


def _chp(scenario: Scenario, seed: int = 0, **kwargs) -> MapClusterHeadProcessor:
    params = chp_defaults(dueling=True)
    eps = AnnealedEpsilon(params.epsilon_start, params.epsilon_growth, 5)
    return MapClusterHeadProcessor(scenario, params, eps, np.random.default_rng(seed), **kwargs)


def _count(module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_the_network_has_the_same_size_at_any_k():
    small, large = _chp(_grid_scenario(5, 3)), _chp(_grid_scenario(200, 7))
    assert _count(small.online) == _count(large.online) == _count(large.target)
    assert _count(small.online) < 10_000


def test_features_do_not_change_when_the_instance_is_scaled_or_moved():
    order = np.array([3, 0, 5, 1, 4, 2])
    rng = np.random.default_rng(1)
    states = np.stack([rng.integers(0, 4, size=6) for _ in range(3)])
    reference = None
    for scale, shift in ((1.0, (0.0, 0.0)), (10.0, (0.0, 0.0)), (1.0, (5e4, -3e3)), (10.0, (-7e3, 2e5))):
        chp = _chp(_grid_scenario(6, scale=scale, shift=shift))
        chp.begin_phase(order)
        x = chp.features(states)
        assert x.shape == (3, 6, 4, len(MAP_FEATURES))
        if reference is None:
            reference = x
        np.testing.assert_allclose(x, reference, rtol=1e-4, atol=1e-5)
    detour = reference[..., MAP_FEATURES.index("detour")]
    assert np.all(detour >= -1e-6)  # the triangle inequality: a detour is never negative


def test_masked_candidates_are_never_chosen():
    s = _grid_scenario(5, 4)
    mask = np.ones(s.num_sensors, dtype=bool)
    for idx in s.members:
        mask[idx[[0, 2]]] = False  # two of the four members of every cluster are no sink candidates
    first = np.array([idx[1] for idx in s.members])
    chp = _chp(s, candidates=mask, initial_heads=first)
    chp.begin_phase(np.arange(5))
    for _ in range(60):
        heads, greedy = chp.step(train=True)
        assert mask[heads].all() and mask[greedy].all()
    assert chp.learn_steps > 0
    prefs = chp.preferences()
    assert np.isnan(prefs[~mask]).all() and np.isfinite(prefs[mask]).all()
    for _, node in chp.ranked_moves(chp.heads_of(chp.state), 3, 100):
        assert mask[node]


def _oracle(s: Scenario) -> float:
    """The optimum tour length: every order (a base: all K!) with its exact best sinks."""
    best = np.inf
    for perm in itertools.permutations(range(s.num_clusters)):
        order = np.array(perm)
        best = min(best, s.tour_length(best_heads(s, order), order))
    return best


def _map_params(**changes) -> GameParams:
    return algorithm("gf-attention").game_params(chp_network="map", **changes)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_learners_with_the_map_chp_reach_the_brute_force_optimum(seed):
    """The learners alone (no local search: the CHP's own choices, no exact sinks) on 5 clusters of 3."""
    s = limbic_scenario(seed=seed, clusters=5, per_cluster=3)
    params = _map_params(local_search=False, nop_epochs=256, rounds=4)
    result = StackelbergGame(s, "gf-attention", seed, game=params).run()
    assert result.tour_length == pytest.approx(_oracle(s), rel=1e-9)


def test_a_checkpoint_of_a_map_chp_game_resumes_to_the_same_result():
    s = limbic_scenario(seed=2, clusters=5, per_cluster=3)
    params = _map_params(local_search=False, nop_epochs=128, rounds=3)
    reference = StackelbergGame(s, "gf-attention", 4, game=params)
    reference.run()
    game = StackelbergGame(s, "gf-attention", 4, game=params)
    game.run(max_epochs=40)
    assert game.chp.learn_steps > 0
    state = copy.deepcopy(game_state(game))
    assert state["params"]["chp_network"] == "map"
    resumed = restore_game(state)
    assert isinstance(resumed.chp, MapClusterHeadProcessor)
    resumed.run()
    for name in ("tour_length", "best_tour_length", "loss", "epsilon"):
        np.testing.assert_array_equal(
            resumed.history.view().column(name), reference.history.view().column(name), err_msg=name
        )
    assert resumed.best_length == reference.best_length


def test_the_map_chp_is_refused_for_the_other_algorithms_in_one_line(tiny_scenario):
    with pytest.raises(ValueError, match=r"^chp_network 'map' \(--chp map\) is only for gf-attention") as e:
        StackelbergGame(tiny_scenario, "gf-dueling", game=GameParams(chp_network="map"))
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="only for gf-attention"):
        algorithm("gf-dqn").game_params(chp_network="map")
    with pytest.raises(ValueError, match="chp_network"):
        GameParams(chp_network="global")
    assert GameParams().chp_network == "paper"  # the paper's CHP stays the default


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, timeout=120)


def test_solve_takes_chp_map_for_gf_attention_and_refuses_it_for_gf_dueling(tmp_path):
    path = tmp_path / "tiny.json"
    limbic_scenario(seed=1, clusters=5, per_cluster=3).save(path)
    out = tmp_path / "result.json"
    common = ("--epochs", "32", "--rounds", "2", "--quiet")
    p = _cli("solve", str(path), "--algo", "gf-attention", "--chp", "map", *common, "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert json.loads(out.read_text())["chp_network"] == "map"
    p = _cli("solve", str(path), "--algo", "gf-dueling", "--chp", "map", *common)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "only for gf-attention" in p.stderr


def test_a_paper_chp_too_large_to_build_is_refused_in_one_line_before_anything_is_built():
    """At 500 clusters of 10 sensors the paper CHP's first layers would hold 160 M weights (5 GB and over
    5 CPU-minutes to build): refused at once, naming the CHP that does build there; 217vm1084's 94 M build."""
    import time

    from core.agents.chp import check_paper_size
    from core.model.gtsplib import read_gtsp
    from core.model.params import ScenarioParams
    from core.model.scenario import generate_scenario
    from tests.helpers import REPO

    big = generate_scenario(ScenarioParams(num_sensors=5000, num_clusters=500), np.random.default_rng(0))
    t0 = time.process_time()
    with pytest.raises(ValueError, match=r"^the paper's CHP at 500 clusters .* --chp map") as e:
        StackelbergGame(big, "gf-attention", 0)
    assert "\n" not in str(e.value) and time.process_time() - t0 < 30
    check_paper_size(read_gtsp(REPO / "bench" / "instances" / "217vm1084.gtsp"), 64)
