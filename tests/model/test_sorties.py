"""Battery and sorties: UavParams' battery fields, and the optimal split checked against brute force."""

import dataclasses
import itertools

import numpy as np
import pytest

from core.model.energy import flight_power, hover_power, total_energy
from core.model.params import UavParams
from core.model.radio import sink_candidates
from core.model.scenario import Scenario, paper_scenario
from core.model.sorties import cluster_reach, split_order, split_route


def test_battery_fields_validated_and_usable_energy():
    uav = UavParams(battery_wh=100.0, reserve_percent=25.0)
    assert uav.battery_j == 360_000.0
    assert uav.usable_energy_j == pytest.approx(270_000.0)
    for bad in (
        {"battery_wh": 0},
        {"battery_wh": float("nan")},
        {"reserve_percent": 100},
        {"reserve_percent": -1},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            UavParams(**bad)


def _random_instance(rng, k):
    pts = rng.uniform(-3000, 3000, size=(k, 2))
    to_base = np.linalg.norm(pts, axis=1)
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    hold = rng.uniform(0, 30, size=k)
    return to_base, legs, hold


def _sortie_energy_time(to_base, legs, hold, i, j, climb, uav):
    length = to_base[i] + legs[i : j - 1].sum() + to_base[j - 1] + climb
    e = flight_power(uav) / uav.speed_mps * length + hover_power(uav) * hold[i:j].sum()
    return e, length / uav.speed_mps + hold[i:j].sum()


def _brute_force(to_base, legs, hold, climb, uav, uavs):
    """Every way to cut each gap of the order as: nothing, a battery swap, or a hand-over to the next UAV."""
    k = len(to_base)
    best_energy = best_makespan = (np.inf, None)
    for cuts in itertools.product((0, 1, 2), repeat=k - 1):
        if sum(c == 2 for c in cuts) > uavs - 1:
            continue
        starts = [0] + [g + 1 for g, c in enumerate(cuts) if c]
        ends = starts[1:] + [k]
        uav_of, u = [], 0
        for s in starts:
            if s > 0 and cuts[s - 1] == 2:
                u += 1
            uav_of.append(u)
        energy, times = 0.0, np.zeros(uavs)
        for i, j, u in zip(starts, ends, uav_of):
            e, t = _sortie_energy_time(to_base, legs, hold, i, j, climb, uav)
            if e > uav.usable_energy_j:
                break
            energy += e
            times[u] += t
        else:
            best_energy = min(best_energy, (energy, cuts), key=lambda x: x[0])
            best_makespan = min(best_makespan, (times.max(), cuts), key=lambda x: x[0])
    return best_energy[0], best_makespan[0]


@pytest.mark.parametrize("seed", range(12))
def test_split_is_optimal_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 8))
    to_base, legs, hold = _random_instance(rng, k)
    uav = UavParams(battery_wh=float(rng.uniform(3, 12)), reserve_percent=20.0)
    uavs = int(rng.integers(1, 4))
    climb = 200.0
    energy_opt, makespan_opt = _brute_force(to_base, legs, hold, climb, uav, uavs)
    for objective in ("energy", "makespan"):
        plan = split_order(to_base, legs, hold, uav, climb_m=climb, uavs=uavs, objective=objective)
        if not np.isfinite(energy_opt):
            assert not plan.feasible
            continue
        assert plan.feasible
        # The sorties partition the order, in order, and each one's figures are recomputed independently.
        assert [s.start for s in plan.sorties] == [0] + [s.stop for s in plan.sorties[:-1]]
        assert plan.sorties[-1].stop == k
        times = np.zeros(uavs)
        for s in plan.sorties:
            e, t = _sortie_energy_time(to_base, legs, hold, s.start, s.stop, climb, uav)
            assert s.energy_j == pytest.approx(e) and s.time_s == pytest.approx(t)
            assert s.energy_j <= uav.usable_energy_j
            assert s.battery_used == pytest.approx(e / uav.battery_j)
            times[s.uav] += t
        assert plan.energy_j == pytest.approx(sum(s.energy_j for s in plan.sorties))
        assert plan.makespan_s == pytest.approx(times.max())
        if objective == "energy":
            assert plan.energy_j == pytest.approx(energy_opt)
        else:
            assert plan.makespan_s == pytest.approx(makespan_opt)
        assert [s.uav for s in plan.sorties] == sorted(s.uav for s in plan.sorties)


def test_one_battery_enough_gives_one_sortie_equal_to_the_route_energy():
    scenario = paper_scenario(0)
    heads, order = scenario.central_nodes, np.arange(scenario.num_clusters)
    uav = UavParams(battery_wh=10_000.0)
    plan = split_route(scenario, heads, order, uav)
    assert len(plan.sorties) == 1 and plan.feasible
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    expected = total_energy(scenario.flight_length(heads, order), volumes, uav)
    assert plan.energy_j == pytest.approx(expected)
    assert plan.sorties[0].length_m == pytest.approx(scenario.flight_length(heads, order))


def test_small_battery_splits_and_more_sorties_cost_more():
    scenario = paper_scenario(0)
    heads, order = scenario.central_nodes, np.arange(scenario.num_clusters)
    big = split_route(scenario, heads, order, UavParams(battery_wh=10_000.0))
    small = split_route(scenario, heads, order, UavParams(battery_wh=110.0))
    assert small.feasible and len(small.sorties) >= 2
    assert small.energy_j > big.energy_j
    assert max(s.energy_j for s in small.sorties) <= UavParams(battery_wh=110.0).usable_energy_j


def test_unreachable_stop_is_flown_alone_and_flagged():
    to_base = np.array([100.0, 50_000.0, 100.0])
    legs = np.array([50_000.0, 50_000.0])
    plan = split_order(to_base, legs, np.zeros(3), UavParams(battery_wh=20.0))
    assert not plan.feasible
    assert (1, 2) in [(s.start, s.stop) for s in plan.sorties]


def test_makespan_with_more_uavs_is_shorter():
    rng = np.random.default_rng(5)
    to_base, legs, hold = _random_instance(rng, 12)
    uav = UavParams(battery_wh=30.0)
    one = split_order(to_base, legs, hold, uav, uavs=1, objective="makespan")
    three = split_order(to_base, legs, hold, uav, uavs=3, objective="makespan")
    assert three.makespan_s < one.makespan_s
    assert three.energy_j >= one.energy_j - 1e-6
    assert {s.uav for s in three.sorties} <= {0, 1, 2}


def test_bad_arguments():
    with pytest.raises(ValueError, match="uavs"):
        split_order([1.0], [], [0.0], UavParams(), uavs=0)
    with pytest.raises(ValueError, match="objective"):
        split_order([1.0], [], [0.0], UavParams(), objective="time")


def _spread(scale: float) -> Scenario:
    """The paper's seed-0 deployment stretched ``scale`` times (far clusters may be out of reach)."""
    s = paper_scenario(0)
    return dataclasses.replace(s, positions=s.positions * scale, base_station=s.base_station * scale)


def test_cluster_reach_is_each_clusters_cheapest_sortie_alone():
    scenario, uav = _spread(4.0), UavParams(battery_wh=150.0)
    reach = cluster_reach(scenario, uav)
    heads = scenario.central_nodes.copy()
    for c, members in enumerate(scenario.members):  # the oracle: every member flown alone by split_route
        alone = []
        for n in members:
            heads[c] = n
            alone.append(split_route(scenario, heads, np.array([c]), uav).energy_j)
        assert reach.need_j[c] == pytest.approx(min(alone))
    far = reach.out_of_reach
    over = {c for c in range(scenario.num_clusters) if reach.need_j[c] > uav.usable_energy_j}
    assert far and set(far) == over
    # the smallest battery that reaches every cluster does, and a hair less does not
    enough = UavParams(battery_wh=reach.min_battery_wh * 1.0001)
    assert not cluster_reach(scenario, enough).out_of_reach
    short = cluster_reach(scenario, UavParams(battery_wh=reach.min_battery_wh * 0.999))
    assert short.out_of_reach == (int(np.argmax(reach.need_j)),)
    text = reach.message(scenario)
    worst = int(np.argmax(reach.need_j))
    assert f"{len(far)} cluster(s) out of reach" in text
    assert f": {int(scenario.cluster_ids[worst])} ({reach.need_j[worst] / 3600:.0f} Wh)" in text
    assert f"at least {np.ceil(reach.min_battery_wh):.0f} Wh at 20 % reserve (--battery-wh)" in text
    assert cluster_reach(paper_scenario(0), UavParams()).message(paper_scenario(0)) == ""


def test_cluster_reach_by_hand_and_with_candidates():
    # base at the origin; cluster 0: nodes 300 m and 1000 m east; cluster 1: one node 2000 m north
    scenario = Scenario(
        positions=np.array([[300.0, 0.0], [1000.0, 0.0], [0.0, 2000.0]]),
        cluster=np.array([0, 0, 1]),
        node_ids=np.array([1, 2, 3]),
        cluster_ids=np.array([0, 1]),
        base_station=np.array([0.0, 0.0]),
        flight_height_m=100.0,
    )
    uav = UavParams()
    j_per_m, p_hover = flight_power(uav) / uav.speed_mps, hover_power(uav)
    hold = scenario.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    reach = cluster_reach(scenario, uav)
    assert reach.need_j[0] == pytest.approx(j_per_m * (2 * 300 + 200) + p_hover * hold[0])
    assert reach.need_j[1] == pytest.approx(j_per_m * (2 * 2000 + 200) + p_hover * hold[1])
    masked = cluster_reach(scenario, uav, np.array([False, True, True]))  # the near node may not be a sink
    assert masked.need_j[0] == pytest.approx(j_per_m * (2 * 1000 + 200) + p_hover * hold[0])
    none = cluster_reach(scenario, UavParams(battery_wh=0.001), np.array([True, True, False]))
    assert np.isinf(none.need_j[1]) and "have no sink candidate" in none.message(scenario)
    with pytest.raises(ValueError, match="mask"):
        cluster_reach(scenario, uav, np.ones(2, dtype=bool))
    assert sink_candidates(scenario, None).mask.all()
