"""The PyVRP reference: optimal on GTSPLIB and on tiny instances whose optimum is found by brute force."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import pyvrp

from core.model.gtsplib import KNOWN_OPTIMA, read_gtsp
from core.model.params import ScenarioParams
from core.model.scenario import Scenario, generate_scenario
from core.routing.reference import ReferenceResult, integer_weights, reference_for_central, solve_reference

INSTANCES = Path(__file__).resolve().parents[3] / "shared" / "instances"


@pytest.fixture(scope="module")
def instances() -> Path:
    if not INSTANCES.is_dir():
        pytest.skip(f"shared GTSPLIB instances not found at {INSTANCES} (expected shared/ beside the repo)")
    return INSTANCES


def tiny(num_sensors: int, num_clusters: int, seed: int, base: bool = True) -> Scenario:
    s = generate_scenario(
        ScenarioParams(num_sensors=num_sensors, num_clusters=num_clusters), np.random.default_rng(seed)
    )
    if base:
        return s
    return Scenario(
        positions=s.positions,
        cluster=s.cluster,
        node_ids=s.node_ids,
        cluster_ids=s.cluster_ids,
        base_station=None,
        name="tiny-cycle",
    )


def brute_force(s: Scenario, heads_allowed: np.ndarray | None = None) -> float:
    """Shortest closed tour over every choice of heads and every visiting order (small K only)."""
    d = s.distance_matrix
    k = s.num_clusters
    choices = [s.members[c] if heads_allowed is None else heads_allowed[c : c + 1] for c in range(k)]
    heads = np.array(list(itertools.product(*choices)))  # (H, K)
    if s.has_base:
        perms = np.array(list(itertools.permutations(range(k))))  # (P, K)
    else:  # a cycle: fix cluster 0 first
        perms = np.array([(0, *p) for p in itertools.permutations(range(1, k))])
    seq = heads[:, perms]  # (H, P, K)
    legs = d[seq[..., :-1], seq[..., 1:]].sum(axis=-1)
    if s.has_base:
        legs = legs + d[s.base_index, seq[..., 0]] + d[seq[..., -1], s.base_index]
    else:
        legs = legs + d[seq[..., -1], seq[..., 0]]
    return float(legs.min())


def assert_valid_tour(s: Scenario, r: ReferenceResult) -> None:
    k = s.num_clusters
    assert r.heads.shape == (k,) and r.order.shape == (k,)
    np.testing.assert_array_equal(s.cluster[r.heads], np.arange(k))
    np.testing.assert_array_equal(np.sort(r.order), np.arange(k))
    assert r.tour_length == s.tour_length(r.heads, r.order)
    assert r.solver_distance / r.weight_scale == pytest.approx(
        r.pyvrp_tour_length, abs=(k + 1) * 0.5 / r.weight_scale
    )
    assert r.tour_length <= r.pyvrp_tour_length
    assert r.iterations > 0 and r.wall_s > 0


# ----------------------------------------------------------------- GTSPLIB (no depot)


@pytest.mark.slow
def test_finds_the_11eil51_optimum(instances: Path) -> None:
    s = read_gtsp(instances / "11eil51.gtsp")
    r = solve_reference(s, time_limit_s=3.0, seed=0)
    assert_valid_tour(s, r)
    assert r.weight_scale == 1
    assert r.tour_length == KNOWN_OPTIMA["11eil51"] == r.solver_distance


@pytest.mark.slow
def test_smallest_cluster_with_several_nodes_becomes_the_depot_set(instances: Path) -> None:
    # Every set of 20rat99 has at least two nodes, so the route must choose among several depots.
    s = read_gtsp(instances / "20rat99.gtsp")
    assert s.cluster_sizes.min() >= 2
    r = solve_reference(s, time_limit_s=2.0, seed=1)
    assert_valid_tour(s, r)
    assert r.tour_length <= KNOWN_OPTIMA["20rat99"] * 1.01


@pytest.mark.slow
@pytest.mark.parametrize("name", ["16eil76", "20kroA100", "40kroA200"])
def test_within_half_a_percent_of_the_optimum(instances: Path, name: str) -> None:
    s = read_gtsp(instances / f"{name}.gtsp")
    r = solve_reference(s, time_limit_s=10.0, seed=0)
    assert_valid_tour(s, r)
    assert KNOWN_OPTIMA[name] <= r.tour_length <= KNOWN_OPTIMA[name] * 1.005


# ----------------------------------------------------------------- tiny instances against brute force


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_with_a_base_station(seed: int) -> None:
    s = tiny(15, 5, seed)  # 3 nodes per cluster: 243 head choices x 120 orders
    r = solve_reference(s, time_limit_s=0.5, seed=seed)
    assert_valid_tour(s, r)
    assert r.weight_scale == 1000  # metres -> integer millimetres
    # The solver sees millimetre-rounded legs: at most 0.5 mm off per leg.
    assert r.tour_length == pytest.approx(brute_force(s), abs=(s.num_clusters + 1) * 1e-3)


@pytest.mark.parametrize("seed", [3, 4])
def test_matches_brute_force_without_a_base_station(seed: int) -> None:
    s = tiny(14, 5, seed, base=False)  # sets of 3, 3, 3, 3, 2: the pair are the depots
    assert s.cluster_sizes.min() == 2
    r = solve_reference(s, time_limit_s=0.5, seed=seed)
    assert_valid_tour(s, r)
    assert r.tour_length == pytest.approx(brute_force(s), abs=(s.num_clusters + 1) * 1e-3)


def test_heads_allowed_fixes_the_heads_and_optimises_the_order() -> None:
    s = tiny(18, 6, 5)
    rng = np.random.default_rng(0)
    heads = np.array([rng.choice(m) for m in s.members])
    r = solve_reference(s, heads_allowed=heads, time_limit_s=0.5)
    np.testing.assert_array_equal(r.heads, heads)
    assert_valid_tour(s, r)
    assert r.tour_length == pytest.approx(brute_force(s, heads), abs=7e-3)
    assert r.tour_length >= solve_reference(s, time_limit_s=0.5).tour_length - 7e-3


def test_reference_for_central_uses_the_central_nodes() -> None:
    s = tiny(18, 6, 6, base=False)
    r = reference_for_central(s, time_limit_s=0.5)
    np.testing.assert_array_equal(r.heads, s.central_nodes)
    assert r.tour_length == pytest.approx(brute_force(s, s.central_nodes), abs=7e-3)


def test_bad_heads_allowed_is_refused() -> None:
    s = tiny(15, 5, 0)
    wrong_cluster = s.central_nodes.copy()
    wrong_cluster[[0, 1]] = wrong_cluster[[1, 0]]
    with pytest.raises(ValueError, match="is not a node of cluster 0"):
        solve_reference(s, heads_allowed=wrong_cluster, time_limit_s=0.1)
    with pytest.raises(ValueError, match="must be 5 integer node indices"):
        solve_reference(s, heads_allowed=s.central_nodes[:4], time_limit_s=0.1)
    with pytest.raises(ValueError, match="time_limit_s"):
        solve_reference(s, time_limit_s=0)


def test_integer_weights_keep_tsplib_integers_and_scale_metres() -> None:
    s = tiny(15, 5, 0)
    w, scale = integer_weights(s)
    assert scale == 1000 and w.dtype == np.int64
    np.testing.assert_allclose(w / 1000, s.distance_matrix, atol=5e-4)


def test_an_infeasible_solver_answer_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    def empty_solution(data: pyvrp.ProblemData, **_: object) -> pyvrp.Result:
        return pyvrp.Result(pyvrp.Solution(data, []), pyvrp.Statistics(), 0, 0.0)

    monkeypatch.setattr(pyvrp, "solve", empty_solution)
    with pytest.raises(RuntimeError, match="no feasible single tour.*complete=False"):
        solve_reference(tiny(15, 5, 0), time_limit_s=0.1)
