"""The UAV-vs-sensors front, checked against brute force on a 4-cluster instance."""

import itertools
import threading

import numpy as np
import pytest

from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.radio import RadioParams, sink_costs
from core.model.scenario import Scenario, generate_scenario
from core.routing.front import price_route, sweep_front, weight_grid
from core.routing.ledger import ledger
from core.routing.objective import RouteObjective
from core.routing.reference import solve_reference

BUDGET_S = 0.1


def tiny(seed: int = 0) -> Scenario:
    return generate_scenario(ScenarioParams(num_sensors=12, num_clusters=4), np.random.default_rng(seed))


def brute_costs(s: Scenario, uav: UavParams, weight: float) -> float:
    """min over every choice of sinks and every order of the one-flight UAV energy + W x sensors (J)."""
    d = s.distance_matrix
    k = s.num_clusters
    heads = np.array(list(itertools.product(*s.members)))  # (H, K)
    perms = np.array(list(itertools.permutations(range(k))))  # (P, K)
    seq = heads[:, perms]
    legs = d[seq[..., :-1], seq[..., 1:]].sum(axis=-1)
    legs = legs + d[s.base_index, seq[..., 0]] + d[seq[..., -1], s.base_index]
    shortest = legs.min(axis=1)  # (H,)
    objective = RouteObjective(s, uav, GameParams())
    costs = sink_costs(s, uav, RadioParams())
    return min(
        objective.single_flight_j(length) + weight * float(costs[h].sum())
        for h, length in zip(heads, shortest, strict=True)
    )


@pytest.fixture(scope="module")
def front():
    s, uav = tiny(), UavParams()
    return s, uav, sweep_front(s, uav, GameParams(), points=6, time_limit_s=BUDGET_S, seed=0)


def test_w0_point_is_the_reference_without_node_costs(front) -> None:
    s, uav, f = front
    plain = solve_reference(s, time_limit_s=BUDGET_S, seed=0)
    zero = f.points[0]
    assert zero.sensor_weight == 0.0
    assert zero.tour_length == pytest.approx(plain.tour_length)
    assert zero.uav_j == pytest.approx(price_route(s, uav, GameParams(), plain.heads, plain.order).uav_j)


def test_every_point_is_the_optimum_of_its_weight(front) -> None:
    s, uav, f = front
    assert f.complete and len(f.points) == 6 == len(f.weights)
    for point in f.points:
        assert point.sorties == 1  # one flight: the brute force's energy is the ledger's
        assert point.cost_j(point.sensor_weight) == pytest.approx(
            brute_costs(s, uav, point.sensor_weight), rel=1e-9
        )


def test_a_larger_weight_never_gives_more_sensor_energy(front) -> None:
    _, _, f = front
    weights = [p.sensor_weight for p in f.points]
    assert weights == sorted(weights) and weights[0] == 0.0 and len(set(weights)) == len(weights)
    sensors = [p.sensor_j for p in f.points]
    uavs = [p.uav_j for p in f.points]
    assert all(a >= b for a, b in itertools.pairwise(sensors))
    assert all(a <= b for a, b in itertools.pairwise(uavs))
    assert sensors[-1] < sensors[0]  # the grid spans a real trade-off, not one route
    lifetimes = [p.lifetime_rounds for p in f.points]
    assert lifetimes[-1] > lifetimes[0]


def test_points_and_central_are_priced_as_the_ledger(front) -> None:
    s, uav, f = front
    point = f.points[-1]
    book = ledger(s, uav, GameParams(), (point.heads, point.order), (f.central.heads, f.central.order))
    assert point.uav_j == pytest.approx(book.game.uav_j)
    assert point.sensor_j == pytest.approx(book.game.sensor_j)
    assert point.lifetime_rounds == book.game.lifetime_rounds
    assert f.central.lifetime_rounds == book.central.lifetime_rounds
    assert np.array_equal(f.central.heads, s.central_nodes)
    assert np.isnan(f.central.sensor_weight)


def test_the_grid_spreads_over_the_instance_scales() -> None:
    s, uav = tiny(), UavParams()
    zero = price_route(s, uav, GameParams(), *_plain(s))
    grid = weight_grid(s, uav, zero, points=8)
    assert grid[0] == 0.0 and len(grid) == 8
    assert np.all(np.diff(grid) > 0)
    ratios = grid[2:] / grid[1:-1]
    assert ratios == pytest.approx(np.full(6, ratios[0]))  # geometric
    with pytest.raises(ValueError, match="points must be an integer >= 2"):
        weight_grid(s, uav, zero, points=1)


def _plain(s: Scenario) -> tuple[np.ndarray, np.ndarray]:
    r = solve_reference(s, time_limit_s=BUDGET_S, seed=0)
    return r.heads, r.order


def test_deterministic_for_a_seed_with_an_iteration_budget() -> None:
    s, uav = tiny(1), UavParams()
    one, two = (sweep_front(s, uav, GameParams(), points=4, max_iterations=50, seed=3) for _ in range(2))
    assert one.weights == two.weights
    for a, b in zip(one.points, two.points, strict=True):
        assert np.array_equal(a.heads, b.heads) and np.array_equal(a.order, b.order)
        assert a.uav_j == b.uav_j and a.sensor_j == b.sensor_j


def test_cancel_stops_early_and_progress_counts_points() -> None:
    s, uav = tiny(), UavParams()
    cancel = threading.Event()
    seen: list[tuple[int, int]] = []

    def progress(done: int, total: int) -> None:
        seen.append((done, total))
        if done == 2:
            cancel.set()

    f = sweep_front(s, uav, GameParams(), points=8, time_limit_s=BUDGET_S, cancel=cancel, progress=progress)
    assert f.cancelled and not f.complete
    assert len(f.points) == 2 and len(f.weights) == 8
    assert seen == [(0, 8), (1, 8), (2, 8)]


def test_radio_range_keeps_every_point_in_range() -> None:
    s, uav = tiny(), UavParams()
    from core.model.radio import reach

    need = reach(s)
    limit = float(max(need[m].min() for m in s.members)) + 1.0
    params = GameParams(radio_range_m=limit)
    f = sweep_front(s, uav, params, points=3, time_limit_s=BUDGET_S)
    for point in (*f.points, f.central):
        assert np.all(need[point.heads] <= limit)
