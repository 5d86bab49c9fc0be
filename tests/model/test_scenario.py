"""Scenario generation, central nodes, distances and the JSON format."""

import json

import numpy as np
import pytest

from core.model.params import ScenarioParams
from core.model.scenario import Scenario, ScenarioError, cycle_lengths, generate_scenario, paper_scenario


def test_paper_scenario_sizes():
    s = paper_scenario(0)
    assert s.num_sensors == 200 and s.num_clusters == 20
    assert np.all(s.cluster_sizes == 10)
    assert s.positions[:, 0].min() >= 0 and s.positions[:, 0].max() <= 7000
    assert s.positions[:, 1].min() >= 0 and s.positions[:, 1].max() <= 2000
    assert s.has_base and s.flight_height_m == 100.0


def test_generation_is_deterministic_by_seed():
    a, b, c = paper_scenario(3), paper_scenario(3), paper_scenario(4)
    assert np.array_equal(a.positions, b.positions)
    assert not np.allclose(a.positions, c.positions)


def test_uneven_split():
    s = generate_scenario(ScenarioParams(num_sensors=23, num_clusters=5), np.random.default_rng(0))
    assert sorted(s.cluster_sizes.tolist()) == [4, 4, 5, 5, 5]


def test_central_node_is_nearest_to_centroid():
    s = paper_scenario(1)
    for k, idx in enumerate(s.members):
        centroid = s.positions[idx].mean(axis=0)
        dists = np.linalg.norm(s.positions[idx] - centroid, axis=1)
        assert s.central_nodes[k] == idx[np.argmin(dists)]
        assert s.cluster[s.central_nodes[k]] == k


def test_tour_length_closed_through_base():
    s = Scenario(
        positions=[[0, 3], [4, 3], [4, 0]],
        cluster=[0, 1, 1],
        node_ids=[10, 11, 12],
        cluster_ids=[0, 1],
        base_station=[0, 0],
        flight_height_m=50,
    )
    # base(0,0) -> (0,3) -> (4,3) -> base: 3 + 4 + 5
    assert s.tour_length([0, 1], [0, 1]) == pytest.approx(12.0)
    assert s.flight_length([0, 1], [0, 1]) == pytest.approx(112.0)  # plus climb and descent
    # base -> (0,3) -> (4,0) -> base: 3 + 5 + 4
    assert s.tour_length([0, 2], [0, 1]) == pytest.approx(12.0)
    assert s.tour_length([0, 2], [1, 0]) == pytest.approx(4 + 5 + 3)


def test_json_round_trip(tmp_path):
    s = paper_scenario(2)
    path = tmp_path / "s.json"
    s.save(path)
    t = Scenario.load(path)
    assert np.allclose(s.positions, t.positions)
    assert np.array_equal(s.cluster, t.cluster)
    assert np.array_equal(s.node_ids, t.node_ids)
    assert np.allclose(s.base_station, t.base_station)
    assert t.flight_height_m == s.flight_height_m


def _doc():
    return {
        "format": "uav-wsn-scenario",
        "version": 1,
        "flight_height_m": 100,
        "base_station": [0, 0],
        "sensors": [
            {"id": 1, "x": 0, "y": 1, "cluster": 0},
            {"id": 2, "x": 5, "y": 1, "cluster": 1},
            {"id": 3, "x": 6, "y": 2, "cluster": 1},
        ],
    }


@pytest.mark.parametrize(
    "mutate,word",
    [
        (lambda d: d.pop("sensors"), "sensors"),
        (lambda d: d["sensors"][1].update(x="abc"), "x must be a finite number"),
        (lambda d: d["sensors"][1].update(x=float("nan")), "finite"),
        (lambda d: d["sensors"][2].update(id=1), "sensor id 1"),
        (lambda d: d["sensors"][0].pop("cluster"), "cluster"),
        (lambda d: [s.update(cluster=0) for s in d["sensors"]], "at least 2 clusters"),
        (lambda d: d.update(clusters=[{"id": 0}, {"id": 1}, {"id": 7}]), "cluster 7 has no sensors"),
        (lambda d: d.update(base_station=[1]), "base_station"),
    ],
)
def test_malformed_scenarios(tmp_path, mutate, word):
    doc = _doc()
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ScenarioError, match=word) as e:
        Scenario.load(path)
    assert "\n" not in str(e.value)


def test_not_json(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{nope")
    with pytest.raises(ScenarioError, match="not valid JSON"):
        Scenario.load(path)


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"num_clusters": 1}, "num_clusters"),
        ({"num_sensors": 5, "num_clusters": 10}, "num_sensors"),
        ({"width_m": 0.0}, "width_m"),
    ],
)
def test_invalid_scenario_params(kwargs, word):
    with pytest.raises(ValueError, match=word):
        ScenarioParams(**kwargs)


def test_cycle_lengths_is_the_tour_length():
    """One definition: a tour is the cycle base -> sinks (or the sinks alone), closing leg included."""
    s = generate_scenario(ScenarioParams(num_sensors=30, num_clusters=6), np.random.default_rng(4))
    heads, order = s.central_nodes, np.array([4, 1, 0, 5, 2, 3])
    legs = [s.base_index, *heads[order], s.base_index]
    by_hand = sum(s.distance_matrix[a, b] for a, b in zip(legs[:-1], legs[1:]))
    assert s.tour_length(heads, order) == pytest.approx(by_hand, rel=1e-12)
    batch = np.array([[s.base_index, *heads[order]], [s.base_index, *heads[order[::-1]]]])
    np.testing.assert_allclose(cycle_lengths(s.distance_matrix, batch), s.tour_length(heads, order))
