"""Launch sites in the model: the scenario's ``launch_sites``, the split over sites against brute force,
``choose_launch_sites`` against a brute-force set cover, and ``cluster_reach`` measured from the nearest
site."""

import dataclasses
import itertools
import json

import numpy as np
import pytest

from core.model.energy import flight_power, hover_power
from core.model.params import ScenarioParams, UavParams
from core.model.scenario import Scenario, ScenarioError, generate_scenario
from core.model.sites import choose_launch_sites
from core.model.sorties import cluster_reach, sites_phrase, split_order, split_route


def _scenario(**changes) -> Scenario:
    """4 clusters of 2 sensors with a base station at the origin (ids not equal to indices)."""
    fields = dict(
        positions=np.array([[100.0, 0.0], [200.0, 50.0], [0.0, 900.0], [80.0, 950.0]] * 2)
        + np.repeat([[0.0, 0.0], [3000.0, 0.0]], 4, axis=0),
        cluster=np.array([0, 0, 1, 1, 2, 2, 3, 3]),
        node_ids=np.arange(101, 109),
        cluster_ids=np.array([10, 20, 30, 40]),
        base_station=np.zeros(2),
        flight_height_m=100.0,
    )
    return Scenario(**{**fields, **changes})


# --------------------------------------------------------------------------------------------- the scenario


def test_launch_sites_round_trip_exactly_through_json(tmp_path):
    sites = np.array([[1234.5678901234, -98.7654321], [0.1 + 0.2, 1e-7], [-5e4, 3.3333333333333335]])
    s = _scenario(launch_sites=sites)
    assert s.num_sites == 4 and s.sites.shape == (4, 2)
    assert s.sites[0].tolist() == [0.0, 0.0] and s.sites[1:].tolist() == sites.tolist()
    doc = json.loads(json.dumps(s.to_dict()))
    assert doc["launch_sites"] == sites.tolist()
    back = Scenario.from_dict(doc)
    assert back.launch_sites.tolist() == sites.tolist()  # bit for bit
    s.save(tmp_path / "s.json")
    loaded = Scenario.load(tmp_path / "s.json")
    assert loaded.launch_sites.tolist() == sites.tolist()
    assert loaded.to_dict() == s.to_dict()
    # site_distances: row 0 the base, row i launch site i, in the scenario's convention
    expected = np.linalg.norm(loaded.sites[:, None, :] - loaded.positions[None, :, :], axis=-1)
    assert loaded.site_distances == pytest.approx(expected)
    assert loaded.site_distances[0] == pytest.approx(loaded.distance_matrix[loaded.base_index, :8])


def test_no_launch_sites_writes_no_key_and_old_documents_read_unchanged():
    s = _scenario()
    doc = s.to_dict()
    assert "launch_sites" not in doc
    assert s.launch_sites is None and s.num_sites == 1 and s.sites.tolist() == [[0.0, 0.0]]
    back = Scenario.from_dict(doc)
    assert back.launch_sites is None and back.to_dict() == doc
    # an empty list (in JSON or in the constructor) is the same as none
    assert Scenario.from_dict({**doc, "launch_sites": []}).launch_sites is None
    assert Scenario.from_dict({**doc, "launch_sites": None}).launch_sites is None
    empty = _scenario(launch_sites=np.zeros((0, 2)))
    assert empty.launch_sites is None and "launch_sites" not in empty.to_dict()
    assert empty.site_distances.shape == (1, 8)
    # no base station: no sites at all
    no_base = _scenario(base_station=None)
    assert no_base.num_sites == 0 and no_base.sites.shape == (0, 2)
    assert no_base.site_distances.shape == (0, 8)


@pytest.mark.parametrize(
    "sites",
    [
        np.array([1.0, 2.0]),  # one flat pair, not a list of pairs
        np.array([[1.0, 2.0, 3.0]]),
        np.zeros((2, 2, 2)),
        np.array([[0.0, np.nan]]),
        np.array([[np.inf, 0.0], [1.0, 1.0]]),
    ],
)
def test_bad_launch_sites_are_refused(sites):
    with pytest.raises(ScenarioError, match=r"launch_sites must be a list of \(x, y\) pairs of finite"):
        _scenario(launch_sites=sites)


def test_launch_sites_need_a_base_station():
    with pytest.raises(ScenarioError, match="launch sites need a base station"):
        _scenario(base_station=None, launch_sites=np.array([[1.0, 2.0]]))
    doc = _scenario(launch_sites=np.array([[1.0, 2.0]])).to_dict()
    with pytest.raises(ScenarioError, match=r"^here.json: launch sites need a base station"):
        Scenario.from_dict({**doc, "base_station": None}, source="here.json")


@pytest.mark.parametrize(
    "value",
    [
        "1,2",
        {"x": 1, "y": 2},
        3,
        [1.0, 2.0],
        [[1.0, 2.0, 3.0]],
        [[1.0]],
        [[1.0, "2"]],
        [[True, 1.0]],
        [(1, 2)],
    ],
)
def test_bad_launch_sites_in_json_are_refused_in_one_line(value):
    doc = _scenario().to_dict()
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({**doc, "launch_sites": value}, source="s.json")
    text = str(e.value)
    assert text.startswith("s.json: ") and "'launch_sites' must be a list of [x, y] pairs" in text
    assert "\n" not in text


def test_non_finite_launch_site_in_json_is_refused():
    doc = _scenario().to_dict()
    with pytest.raises(ScenarioError, match=r"^s.json: launch_sites must be .* finite numbers"):
        Scenario.from_dict({**doc, "launch_sites": [[0.0, float("nan")]]}, source="s.json")


# --------------------------------------------------------------------------------------------- the split


def _sortie(to_sites, legs, hold, i, j, site, climb, uav):
    """Length, energy and time of sortie i..j-1 flown from ``site`` (computed independently)."""
    length = to_sites[site, i] + legs[i : j - 1].sum() + to_sites[site, j - 1] + climb
    energy = flight_power(uav) / uav.speed_mps * length + hover_power(uav) * hold[i:j].sum()
    return length, energy, length / uav.speed_mps + hold[i:j].sum()


def _brute_force_split(to_sites, legs, hold, climb, uav):
    """Every cut of the order into contiguous sorties and every site for every sortie: the least total
    energy with every sortie within the usable battery; (energy, [(start, stop, site), ...])."""
    s, k = to_sites.shape
    best = (np.inf, None)
    for cuts in itertools.product((False, True), repeat=k - 1):
        starts = [0] + [g + 1 for g, cut in enumerate(cuts) if cut]
        bounds = list(zip(starts, starts[1:] + [k]))
        for sites in itertools.product(range(s), repeat=len(bounds)):
            energies = [
                _sortie(to_sites, legs, hold, i, j, site, climb, uav)[1]
                for (i, j), site in zip(bounds, sites)
            ]
            if max(energies) <= uav.usable_energy_j and sum(energies) < best[0]:
                best = (sum(energies), [(i, j, site) for (i, j), site in zip(bounds, sites)])
    return best


@pytest.mark.parametrize("seed", range(6))
def test_split_over_sites_equals_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    k = 5 + seed % 2
    stops = rng.uniform(-4000, 4000, size=(k, 2))
    sites = np.vstack([[0.0, 0.0], rng.uniform(-4000, 4000, size=(int(rng.integers(1, 3)), 2))])
    to_sites = np.linalg.norm(sites[:, None, :] - stops[None, :, :], axis=-1)
    legs = np.linalg.norm(np.diff(stops, axis=0), axis=1)
    hold = rng.uniform(0, 30, size=k)
    climb = 200.0
    big = UavParams(battery_wh=1e4)
    alone = max(_sortie(to_sites, legs, hold, i, i + 1, 0, climb, big)[1] for i in range(k))
    whole = min(_sortie(to_sites, legs, hold, 0, k, s, climb, big)[1] for s in range(len(sites)))
    usable = max(1.05 * alone, whole / 2.5)  # every stop fits alone from the base, the order does not
    uav = UavParams(battery_wh=usable / 0.8 / 3600)

    energy, _ = _brute_force_split(to_sites, legs, hold, climb, uav)
    plan = split_order(to_sites, legs, hold, uav, climb_m=climb)
    assert plan.feasible and len(plan.sorties) >= 2
    assert any(s.site for s in plan.sorties)  # these instances fly some sortie from a launch site
    assert plan.energy_j == pytest.approx(energy, rel=1e-9)
    assert [s.start for s in plan.sorties] == [0] + [s.stop for s in plan.sorties[:-1]]
    assert plan.sorties[-1].stop == k
    for s in plan.sorties:
        ends = to_sites[:, s.start] + to_sites[:, s.stop - 1]
        assert s.site == int(np.argmin(ends))  # the site that makes it shortest
        length, e, t = _sortie(to_sites, legs, hold, s.start, s.stop, s.site, climb, uav)
        assert s.length_m == pytest.approx(length) and s.energy_j == pytest.approx(e)
        assert s.time_s == pytest.approx(t) and s.battery_used == pytest.approx(e / uav.battery_j)
        assert s.energy_j <= uav.usable_energy_j
    # The base's row alone is the one-site split, never cheaper than with the sites.
    base_only = split_order(to_sites[0], legs, hold, uav, climb_m=climb)
    assert all(s.site == 0 for s in base_only.sorties)
    assert base_only.energy_j > plan.energy_j
    # (1, K) is the same as (K,)
    assert split_order(to_sites[:1], legs, hold, uav, climb_m=climb).energy_j == pytest.approx(
        base_only.energy_j
    )
    # With every site at the same place as another, the lowest index wins the tie.
    twin = split_order(np.vstack([to_sites, to_sites[:1]]), legs, hold, uav, climb_m=climb)
    assert [s.site for s in twin.sorties] == [s.site for s in plan.sorties]


def test_split_order_refuses_an_empty_site_list():
    with pytest.raises(ValueError, match=r"\(K,\) or \(S, K\)"):
        split_order(np.zeros((0, 3)), [1.0, 1.0], [0.0] * 3, UavParams())
    with pytest.raises(ValueError, match=r"\(K,\) or \(S, K\)"):
        split_order(np.zeros((1, 2, 3)), [1.0, 1.0], [0.0] * 3, UavParams())


def test_split_route_flies_far_clusters_from_the_site_beside_them():
    # clusters 0, 1 near the base, 2, 3 about 3 km east with a launch site among them
    s = _scenario(launch_sites=np.array([[3100.0, 500.0]]))
    heads, order = s.central_nodes, np.array([0, 1, 2, 3])
    uav = UavParams(battery_wh=40.0)
    plan = split_route(s, heads, order, uav)
    assert plan.feasible
    assert [(x.start, x.stop, x.site) for x in plan.sorties] == [(0, 2, 0), (2, 4, 1)]
    for x in plan.sorties:
        length = s.flight_length(heads, order[x.start : x.stop], x.site)
        assert x.length_m == pytest.approx(length)
    assert sites_phrase(x.site for x in plan.sorties) == " from 2 sites (base, launch site 1)"
    assert sites_phrase([0, 0]) == "" and sites_phrase([]) == ""
    assert sites_phrase([2, 2]) == " from 1 site (launch site 2)"
    # tour_length from a site: site -> stops -> site
    seq = heads[order[2:]]
    d = np.linalg.norm(s.positions[seq] - [3100.0, 500.0], axis=1)
    assert s.tour_length(heads, order[2:], 1) == pytest.approx(
        d[0] + np.linalg.norm(s.positions[seq[0]] - s.positions[seq[1]]) + d[1]
    )
    assert s.flight_length(heads, order[2:], 1) == pytest.approx(s.tour_length(heads, order[2:], 1) + 200.0)


# --------------------------------------------------------------------------------------------- choosing


def _wide(seed: int) -> Scenario:
    """12 sensors in 6 clusters over 30 km x 8 km, base at the middle of the left edge."""
    params = ScenarioParams(
        num_sensors=12, num_clusters=6, width_m=30_000.0, depth_m=8000.0, cluster_spread_m=300.0
    )
    return generate_scenario(params, np.random.default_rng(seed))


def _covers(scenario: Scenario, uav: UavParams) -> tuple[np.ndarray, np.ndarray]:
    """(base (K,), sensors (N, K)): which clusters the base, and a launch site at each sensor, reach
    (``cluster_reach`` of a scenario with that one site)."""
    limit = uav.usable_energy_j
    base = cluster_reach(scenario, uav).need_j <= limit
    at = np.array(
        [
            cluster_reach(dataclasses.replace(scenario, launch_sites=scenario.positions[[p]]), uav).need_j
            <= limit
            for p in range(scenario.num_sensors)
        ]
    )
    return base, at


def _fewest(base: np.ndarray, at: np.ndarray) -> int:
    """Brute force over every subset of the sensors, smallest first."""
    for size in range(len(at) + 1):
        for combo in itertools.combinations(range(len(at)), size):
            if (base | at[list(combo)].any(axis=0)).all():
                return size
    raise AssertionError("no cover")


@pytest.mark.parametrize("seed", range(4))
def test_chosen_sites_reach_every_cluster_and_are_the_fewest(seed):
    scenario, uav = _wide(seed), UavParams(battery_wh=60.0)
    assert cluster_reach(scenario, uav).out_of_reach  # the base alone is not enough
    sites = choose_launch_sites(scenario, uav)
    assert sites.ndim == 2 and sites.shape[1] == 2 and len(sites)
    # every site is a sensor's position
    for p in sites:
        assert np.any(np.all(scenario.positions == p, axis=1))
    placed = dataclasses.replace(scenario, launch_sites=sites)
    reach = cluster_reach(placed, uav)
    assert reach.out_of_reach == () and reach.sites == 1 + len(sites)
    assert reach.message(placed) == ""
    base, at = _covers(scenario, uav)
    assert len(sites) == _fewest(base, at)
    # the sites already there are kept: nothing further is needed
    assert choose_launch_sites(placed, uav).shape == (0, 2)
    # one of them given: the others (or as many) are added, and together they reach every cluster
    partial = dataclasses.replace(scenario, launch_sites=sites[:1])
    more = choose_launch_sites(partial, uav)
    assert len(more) == len(sites) - 1
    both = dataclasses.replace(scenario, launch_sites=np.vstack([sites[:1], more]))
    assert cluster_reach(both, uav).out_of_reach == ()


def test_chosen_sites_keep_to_the_candidates():
    scenario, uav = _wide(1), UavParams(battery_wh=60.0)
    mask = np.ones(scenario.num_sensors, dtype=bool)
    mask[scenario.members[0][0]] = False
    sites = choose_launch_sites(scenario, uav, mask)
    reach = cluster_reach(dataclasses.replace(scenario, launch_sites=sites), uav, mask)
    assert reach.out_of_reach == ()


def test_no_site_needed_when_the_base_reaches_everything():
    scenario = _wide(0)
    uav = UavParams(battery_wh=1e4)
    assert cluster_reach(scenario, uav).out_of_reach == ()
    assert choose_launch_sites(scenario, uav).shape == (0, 2)


def _line(cluster_ids=(0, 1, 2, 3)) -> Scenario:
    """Sensors along a line, the base 60 km away (out of reach of everything on ~84 Wh):
    cluster 0 at x = 0; cluster 1 at 1000 and 4500; cluster 3 at 9000; cluster 2 at 13000."""
    return Scenario(
        positions=np.array([[0.0, 0.0], [1000.0, 0.0], [4500.0, 0.0], [9000.0, 0.0], [13_000.0, 0.0]]),
        cluster=np.array([0, 1, 1, 3, 2]),
        node_ids=np.arange(5),
        cluster_ids=np.array(cluster_ids),
        base_station=np.array([0.0, -60_000.0]),
        flight_height_m=100.0,
    )


def _cover_energy(scenario: Scenario, uav: UavParams, sites: np.ndarray) -> float:
    """Summed over the clusters: the least out-and-back energy from the given sites (``cluster_reach``
    of the scenario with those sites; the base reaches nothing here)."""
    return float(cluster_reach(dataclasses.replace(scenario, launch_sites=sites), uav).need_j.sum())


def test_among_the_fewest_sites_the_least_energy_is_kept():
    """The module's rule: among covers of the least size, the one whose sites need the least summed
    out-and-back energy over the clusters. Sites reach about 6.2 km out and back here: the sensor at 4500
    reaches clusters {0, 1, 3}, the one at 9000 {1, 2, 3}, the ones at 0 and 1000 only {0, 1} and the one at
    13000 {2, 3}. Two sites are the fewest; {4500, 9000} flies 4.5 + 4 km out to the clusters it does not
    sit in, {0, 9000}, {1000, 9000} or {0, 13000} only 1 + 4 km."""
    scenario = _line()
    uav = UavParams(battery_wh=240_000 / 0.8 / 3600)
    assert len(cluster_reach(scenario, uav).out_of_reach) == 4
    sites = choose_launch_sites(scenario, uav)
    assert len(sites) == 2
    assert cluster_reach(dataclasses.replace(scenario, launch_sites=sites), uav).out_of_reach == ()
    pairs = [scenario.positions[list(c)] for c in itertools.combinations(range(5), 2)]
    covers = [
        p for p in pairs if not cluster_reach(dataclasses.replace(scenario, launch_sites=p), uav).out_of_reach
    ]
    least = min(_cover_energy(scenario, uav, p) for p in covers)
    assert _cover_energy(scenario, uav, sites) == pytest.approx(least), (
        f"chose {sites.tolist()} ({_cover_energy(scenario, uav, sites):.0f} J summed out and back); "
        f"another pair of sites needs {least:.0f} J"
    )


def test_a_cluster_no_site_can_serve_is_named():
    # cluster 30's data take longer to collect than the battery can hover
    uav = UavParams(battery_wh=20.0)
    hover_s = uav.usable_energy_j / hover_power(uav)
    volumes = np.array([1e6, 1e6, 2.0 * hover_s * uav.transmission_rate_bps, 1e6])
    far = _scenario(
        base_station=np.array([0.0, -50_000.0]), data_volume_bits=volumes
    )  # nothing in reach from the base
    with pytest.raises(ValueError, match=r"^cluster 30 cannot be served on 16\.0 Wh usable"):
        choose_launch_sites(far, uav)
    # a cluster without a sink candidate cannot be served either
    mask = np.ones(8, dtype=bool)
    mask[far.members[3]] = False
    with pytest.raises(ValueError, match="cluster 40"):
        choose_launch_sites(dataclasses.replace(far, data_volume_bits=None), uav, mask)
    with pytest.raises(ValueError, match="base station"):
        choose_launch_sites(_scenario(base_station=None), uav)


# --------------------------------------------------------------------------------------------- reach


def test_cluster_reach_measures_from_the_nearest_site():
    # the base 50 km south of everything: no cluster in reach on the default battery
    s = _scenario(base_station=np.array([0.0, -50_000.0]))
    uav = UavParams(battery_wh=25.0)  # about 3.7 km out and back: the two halves are 3 km apart
    j_per_m, p_hover = flight_power(uav) / uav.speed_mps, hover_power(uav)
    hold = uav.data_volume_bits / uav.transmission_rate_bps
    alone = cluster_reach(s, uav)
    assert alone.out_of_reach == (0, 1, 2, 3) and alone.sites == 1
    # a launch site at one member of cluster 2: that cluster needs only the climb and the hover
    member = s.members[2][1]
    site = dataclasses.replace(s, launch_sites=s.positions[[member]])
    reach = cluster_reach(site, uav)
    assert reach.sites == 2
    assert reach.need_j[2] == pytest.approx(j_per_m * 200.0 + p_hover * hold)
    for c, members in enumerate(s.members):  # each cluster from its nearest site, its nearest member
        d = np.linalg.norm(site.sites[:, None, :] - s.positions[members][None, :, :], axis=-1).min()
        assert reach.need_j[c] == pytest.approx(j_per_m * (2 * d + 200.0) + p_hover * hold)
    assert 2 not in reach.out_of_reach and reach.out_of_reach == (0, 1)
    text = reach.message(site)
    assert "2 cluster(s) out of reach from the base and its 1 launch site(s)" in text
    assert "these sites reach every cluster only with a battery of at least" in text
    assert "import --launch-sites auto" in text
    # two sites, one beside each half of the deployment: every cluster in reach
    both = dataclasses.replace(s, launch_sites=s.positions[[s.members[0][0], s.members[2][0]]])
    assert cluster_reach(both, uav).out_of_reach == ()


@pytest.mark.parametrize("wind", [None, "8,270"])
def test_a_site_is_priced_around_no_fly_zones_as_its_flights_are(wind):
    """site_needs (what the site choice weighs) equals the need its sorties have once the site is there:
    detoured around the walls, and in a wind each detour piece at its own heading."""
    from core.model.nofly import NoFlyZones
    from core.model.scenario import paper_scenario
    from core.model.sites import site_needs
    from core.model.wind import Wind, hover_power_in_wind, in_wind

    walls = NoFlyZones(
        (np.array([[2000.0, 200.0], [2300.0, 200.0], [2300.0, 1800.0], [2000.0, 1800.0]]),), ("wall",)
    )
    sc = dataclasses.replace(paper_scenario(0), no_fly=walls, wind=Wind.parse(wind) if wind else None)
    uav = UavParams()
    mask = ~sc.in_no_fly
    pts = sc.positions[[3, 77, 150]]  # sensors on either side of the wall
    need = site_needs(sc, uav, pts, mask)
    with_sites = in_wind(dataclasses.replace(sc, launch_sites=pts), uav)
    loop = with_sites.site_distances[1:] + with_sites.site_return_distances[1:]
    hold = sc.cluster_data_volume(uav.data_volume_bits) / uav.transmission_rate_bps
    j_per_m = flight_power(uav) / uav.speed_mps
    for c, members in enumerate(sc.members):
        nodes = members[mask[members]]
        want = j_per_m * (loop[:, nodes].min(axis=1) + 2 * sc.flight_height_m)
        want = want + hover_power_in_wind(uav, sc.wind) * hold[c]
        np.testing.assert_allclose(need[:, c], want, rtol=1e-9)
    # The wall makes some of those loops longer than the straight ones.
    straight = site_needs(dataclasses.replace(sc, no_fly=None), uav, pts, mask)
    assert (need > straight + 1.0).any() and (need >= straight - 1e-6).all()
