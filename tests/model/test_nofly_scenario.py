"""No-fly zones in a Scenario: detoured distances, unchanged ones without blocked legs, the sink mask, the
refusals and the scenario JSON."""

import dataclasses
import json

import numpy as np
import pytest

from core.model.nofly import VERTEX_MARGIN_M, NoFlyZones
from core.model.params import UavParams
from core.model.radio import RadioParams, sink_candidates, sink_costs
from core.model.scenario import Scenario, ScenarioError, paper_scenario

WALL = np.array([[3000.0, 300.0], [3300.0, 300.0], [3300.0, 1700.0], [3000.0, 1700.0]])


def _zoned(scenario, *polys, clearance=2.0):
    return dataclasses.replace(scenario, no_fly=NoFlyZones(tuple(polys), clearance_m=clearance))


def test_zones_away_from_every_leg_change_no_distance_and_no_json():
    s = paper_scenario(0)
    far = _zoned(s, WALL + [20_000.0, 0.0])
    assert np.array_equal(far.distance_matrix, s.distance_matrix)  # bitwise
    assert np.array_equal(far.site_distances, s.site_distances)
    assert "no_fly" not in s.to_dict()
    assert json.dumps(paper_scenario(0).to_dict()) == json.dumps(s.to_dict())


def test_a_wall_lengthens_exactly_the_legs_across_it():
    s = paper_scenario(0)
    z = _zoned(s, WALL)
    d0, d = s.distance_matrix, z.distance_matrix
    pts = np.vstack([s.positions, s.base_station])
    clear = ~z.no_fly.blocked(np.repeat(pts, len(pts), 0), np.tile(pts, (len(pts), 1))).reshape(len(pts), -1)
    assert np.array_equal(d[clear], d0[clear])
    inside = np.append(z.in_no_fly, False)
    across = ~clear & ~inside[:, None] & ~inside[None, :]
    assert across.sum() > 1000
    assert np.all(d[across] > d0[across])
    assert np.array_equal(d, d.T)
    # One pair by hand: over the wall's top or its bottom, by one or both of its corners 2 m out (the
    # clearance), whichever way is shortest and in sight (the wall is the only zone).
    west = np.flatnonzero(s.positions[:, 0] < 2500)
    east = np.flatnonzero(s.positions[:, 0] > 3800)
    pairs = [(i, j) for i in west for j in east if across[i, j]]
    assert pairs
    i, j = pairs[0]
    p, q = s.positions[i], s.positions[j]
    ways = []
    m = 2.0 + VERTEX_MARGIN_M
    for y in (1700.0 + m, 300.0 - m):
        a, b = np.array([3000.0 - m, y]), np.array([3300.0 + m, y])
        ways += [[p, a, q], [p, b, q], [p, a, b, q]]
    lengths = [
        sum(np.linalg.norm(u - v) for u, v in zip(w[:-1], w[1:]))
        for w in ways
        if not z.no_fly.blocked(np.array(w[:-1]), np.array(w[1:])).any()
    ]
    assert d[i, j] == pytest.approx(min(lengths), abs=1e-3)


def test_a_sensor_inside_a_zone_sends_but_is_never_a_sink():
    s = paper_scenario(0)
    c = s.members[3]
    box = s.positions[c[0]] + np.array([[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]])
    z = _zoned(s, box, clearance=1.0)
    assert z.in_no_fly[c[0]] and z.in_no_fly.sum() >= 1
    cands = sink_candidates(z, None)
    assert not cands.mask[c[0]] and cands.mask[~z.in_no_fly].all() and not cands.uncovered
    assert sink_candidates(s, None).mask.all()  # without zones: every node
    ranged = sink_candidates(z, 10_000.0)
    assert not ranged.mask[c[0]]
    # The radio goes through the zone: the sensors' energy is that of the scenario without it.
    uav = UavParams()
    assert np.array_equal(sink_costs(z, uav, RadioParams()), sink_costs(s, uav, RadioParams()))


def test_refusals_in_one_line():
    s = paper_scenario(0)
    members = s.positions[s.members[5]]
    lo, hi = members.min(axis=0) - 10, members.max(axis=0) + 10
    cover = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    with pytest.raises(ScenarioError, match=f"cluster {int(s.cluster_ids[5])}: every sensor lies inside"):
        _zoned(s, cover)
    base = s.base_station + np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    with pytest.raises(ScenarioError, match="the base station lies inside no-fly zone 'zone 1'"):
        _zoned(s, base)
    explicit = Scenario(
        positions=np.zeros((2, 2)),
        cluster=np.array([0, 1]),
        node_ids=np.array([1, 2]),
        cluster_ids=np.array([0, 1]),
        distance="explicit",
        explicit_distances=np.array([[0.0, 1.0], [1.0, 0.0]]),
    )
    with pytest.raises(ScenarioError, match="explicit-distance instance has none"):
        dataclasses.replace(explicit, no_fly=NoFlyZones((WALL,)))


def test_launch_sites_fly_around_too():
    s = dataclasses.replace(paper_scenario(0), launch_sites=np.array([[6000.0, 1000.0]]))
    z = _zoned(s, WALL)
    d0, d = s.site_distances, z.site_distances
    west = (s.positions[:, 0] < 2900) & ~z.in_no_fly
    assert np.all(d[1, west] >= d0[1, west]) and np.any(d[1, west] > d0[1, west])
    assert np.allclose(d[0], z.distance_matrix[z.base_index, : z.num_sensors], rtol=0, atol=1e-9)


def test_scenario_json_keeps_the_zones(tmp_path):
    z = _zoned(paper_scenario(1), WALL, clearance=5.0)
    path = tmp_path / "s.json"
    z.save(path)
    doc = json.loads(path.read_text())
    assert doc["no_fly"]["clearance_m"] == 5.0 and len(doc["no_fly"]["zones"]) == 1
    back = Scenario.load(path)
    assert np.array_equal(back.distance_matrix, z.distance_matrix)
    doc["no_fly"]["zones"][0]["polygon"] = [[0, 0], [1, 1]]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ScenarioError, match="no_fly: no-fly zone 1: a polygon needs at least 3") as e:
        Scenario.load(bad)
    assert str(bad) in str(e.value)
