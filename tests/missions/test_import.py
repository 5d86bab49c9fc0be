"""Importing sensor files: CSV and GeoJSON, k-means, balanced clusters, malformed files, arbitrary bytes."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.missions import geo
from core.missions.clustering import balanced_kmeans, capacitated_assignment, kmeans
from core.missions.importers import SensorImportError, import_sensors
from core.model.scenario import Scenario, ScenarioError


def write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(content, str):
        p.write_text(content, encoding="utf-8")
    else:
        p.write_bytes(content)
    return p


def feature(lon, lat, **props):
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]}, "properties": props}


def collection(*features, **extra):
    return json.dumps({"type": "FeatureCollection", **extra, "features": list(features)})


def blobs(n_per, centres, spread, seed=0):
    rng = np.random.default_rng(seed)
    return np.vstack([c + rng.normal(0, spread, (n_per, 2)) for c in centres])


# --------------------------------------------------------------------------------------------- CSV


def test_metric_csv_with_clusters_and_volumes(tmp_path):
    p = write(
        tmp_path,
        "field.csv",
        "id,x,y,cluster,data_volume_bits,name\n"
        "10,0,0,7,100,a\n11,10,0,7,50,b\n12,500,500,3,25,c\n13,510,490,3,25,d\n",
    )
    s = import_sensors(p, flight_height_m=80.0)
    assert s.node_ids.tolist() == [10, 11, 12, 13]
    assert s.cluster_ids.tolist() == [3, 7]
    assert s.cluster_ids[s.cluster].tolist() == [7, 7, 3, 3]
    assert s.data_volume_bits.tolist() == [50.0, 150.0]  # sums per cluster, in cluster-id order
    assert s.origin_latlon is None and s.flight_height_m == 80.0 and s.name == "field"
    assert np.allclose(s.base_station, s.positions.mean(axis=0))  # default base: the sensors' centroid
    assert np.allclose(s.positions[2], [500, 500])


def test_latlon_csv_projects_around_the_centroid(tmp_path):
    lat = [52.50, 52.51, 52.52, 52.53]
    lon = [13.40, 13.42, 13.41, 13.39]
    rows = "".join(f"{a};{b}\n" for a, b in zip(lat, lon))
    p = write(tmp_path, "s.csv", "Latitude;Longitude\n" + rows)  # aliases, case, ';' delimiter
    s = import_sensors(p, num_clusters=2)
    assert s.origin_latlon == pytest.approx((np.mean(lat), np.mean(lon)))
    x, y = geo.to_local(lat, lon, s.origin_latlon)
    assert np.allclose(s.positions, np.column_stack([x, y]), atol=1e-9)
    assert s.node_ids.tolist() == [0, 1, 2, 3]
    # the scenario JSON keeps the origin
    s.save(tmp_path / "scenario.json")
    again = Scenario.load(tmp_path / "scenario.json")
    assert again.origin_latlon == pytest.approx(s.origin_latlon)


def test_given_base_station_and_blank_lines(tmp_path):
    p = write(tmp_path, "s.csv", "x,y,cluster\n\n0,0,1\n\n10,0,2\r\n")
    s = import_sensors(p, base_station=(-5, 3))
    assert s.base_station.tolist() == [-5.0, 3.0]


def test_delimiter_is_read_from_the_first_non_blank_line(tmp_path):
    p = write(tmp_path, "s.csv", "  \n\nx\ty\tcluster\n0\t0\t1\n1\t1\t2\n")
    assert import_sensors(p).positions.tolist() == [[0.0, 0.0], [1.0, 1.0]]


def test_utf8_bom_is_accepted(tmp_path):
    p = write(tmp_path, "s.csv", "\ufeffx,y,cluster\n0,0,1\n1,1,2\n".encode("utf-8"))
    assert import_sensors(p).num_sensors == 2


# --------------------------------------------------------------------------------------------- GeoJSON


def test_geojson_points(tmp_path):
    doc = collection(
        feature(13.40, 52.50, id=5, cluster=0, data_volume_bits=10),
        {**feature(13.41, 52.51, cluster=1, data_volume_bits=20), "id": 6},  # Feature-level id
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [13.42, 52.52, 35.0]},
            "properties": {"id": 7, "cluster": 1, "data_volume_bits": 30},
        },
    )
    s = import_sensors(write(tmp_path, "s.geojson", doc))
    assert s.node_ids.tolist() == [5, 6, 7]
    assert s.cluster_sizes.tolist() == [1, 2]
    assert s.data_volume_bits.tolist() == [10.0, 50.0]
    assert s.origin_latlon == pytest.approx((52.51, 13.41))


def test_geojson_base_feature_and_skipped_route_features(tmp_path):
    doc = collection(
        {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]},
            "properties": {"kind": "route"},
        },
        feature(100.0, 0.0, kind="sink", cluster=0),
        feature(-50.0, -20.0, kind="base"),
        feature(0.0, 0.0, kind="sensor", id=1, cluster=0),
        feature(100.0, 0.0, kind="sensor", id=2, cluster=1),
        crs="local metric, metres",
    )
    s = import_sensors(write(tmp_path, "s.geojson", doc))
    assert s.origin_latlon is None
    assert s.positions.tolist() == [[0.0, 0.0], [100.0, 0.0]]
    assert s.base_station.tolist() == [-50.0, -20.0]
    given = import_sensors(write(tmp_path, "t.geojson", doc), base_station=(1, 2))
    assert given.base_station.tolist() == [1, 2]


def test_format_is_sniffed_for_unknown_suffixes(tmp_path):
    doc = collection(feature(13.40, 52.50, cluster=0), feature(13.41, 52.51, cluster=1))
    assert import_sensors(write(tmp_path, "sensors.dat", doc)).origin_latlon is not None
    assert import_sensors(write(tmp_path, "sensors.xyz", "x,y,cluster\n0,0,0\n1,1,1\n")).num_sensors == 2


# --------------------------------------------------------------------------------------------- clustering


@pytest.mark.parametrize("k", [2, 5, 20])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kmeans_gives_k_non_empty_clusters(tmp_path, k, seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 1000, (60, 2))
    p = write(tmp_path, "s.csv", "x,y\n" + "".join(f"{x},{y}\n" for x, y in pts))
    s = import_sensors(p, num_clusters=k, seed=seed)
    assert s.num_clusters == k and np.all(s.cluster_sizes > 0)
    again = import_sensors(p, num_clusters=k, seed=seed)
    assert np.array_equal(s.cluster, again.cluster)  # the seed fixes the clustering


def test_kmeans_finds_well_separated_blobs():
    centres = np.array([[0, 0], [1000, 0], [0, 1000], [1000, 1000]])
    pts = blobs(25, centres, 20.0)
    labels = kmeans(pts, 4, np.random.default_rng(0))
    truth = np.repeat(np.arange(4), 25)
    for c in range(4):  # each blob is exactly one cluster
        assert len(set(labels[truth == c].tolist())) == 1
    assert len(set(labels.tolist())) == 4


def test_kmeans_with_coincident_points_keeps_every_cluster():
    pts = np.array([[0.0, 0.0]] * 8 + [[5.0, 5.0]] * 2)
    labels = kmeans(pts, 4, np.random.default_rng(0))
    assert np.all(np.bincount(labels, minlength=4) > 0)


@pytest.mark.parametrize("n, k", [(60, 7), (10, 4), (100, 10), (23, 2), (9, 9), (50, 3)])
@pytest.mark.parametrize("seed", [0, 3])
def test_balanced_sizes_differ_by_at_most_one(tmp_path, n, k, seed):
    rng = np.random.default_rng(seed)
    # deliberately unbalanced input: one dense blob and a sparse scatter
    pts = np.vstack([rng.normal(0, 10, (n // 2, 2)), rng.uniform(-1000, 1000, (n - n // 2, 2))])
    p = write(tmp_path, "s.csv", "x,y\n" + "".join(f"{x},{y}\n" for x, y in pts))
    s = import_sensors(p, num_clusters=k, balanced=True, seed=seed)
    sizes = s.cluster_sizes
    assert s.num_clusters == k and sizes.sum() == n
    assert sizes.max() - sizes.min() <= 1


def test_balanced_keeps_equal_blobs_intact():
    centres = np.array([[0, 0], [1000, 0], [0, 1000]])
    pts = blobs(10, centres, 15.0, seed=4)
    labels = balanced_kmeans(pts, 3, np.random.default_rng(0))
    truth = np.repeat(np.arange(3), 10)
    for c in range(3):
        assert len(set(labels[truth == c].tolist())) == 1


def test_capacitated_assignment_respects_capacities():
    d = np.random.default_rng(0).uniform(0, 1, (17, 5))
    labels = capacitated_assignment(d)
    assert sorted(np.bincount(labels, minlength=5).tolist()) == [3, 3, 3, 4, 4]


# --------------------------------------------------------------------------------------------- malformed

CSV_ROWS = "".join(f"{i},{i * 10.0},{i * 5.0}\n" for i in range(1, 5))

BAD_FILES = [
    # (name, content, kwargs, expected message fragment)
    (
        "sensors.csv",
        "x,y\n0,0\n1,1\n2,2\n3,3\n4,4\nabc,5\n",
        {"num_clusters": 2},
        "sensors.csv line 7: column 'x' is not a number: 'abc'",
    ),
    ("s.csv", "lat,lon\n52.5,13.4\nNaN,13.4\n", {"num_clusters": 2}, "line 3: NaN in column 'lat'"),
    (
        "s.csv",
        "lat,lon\n52.5,13.4\n91.5,13.4\n",
        {"num_clusters": 2},
        "line 3: latitude 91.5 out of range [-90, 90]",
    ),
    (
        "s.csv",
        "lat,lon\n52.5,13.4\n52.5,181\n",
        {"num_clusters": 2},
        "longitude 181 out of range [-180, 180]",
    ),
    (
        "s.csv",
        "id,x,y\n1,0,0\n2,1,1\n12,2,2\n4,3,3\n5,4,4\n6,5,5\n7,6,6\n12,7,7\n",
        {"num_clusters": 2},
        "duplicate sensor id 12 (lines 4 and 9)",
    ),
    ("s.csv", "x,z\n0,0\n1,1\n", {"num_clusters": 2}, "missing column 'y'"),
    ("s.csv", "lat,height\n0,0\n1,1\n", {"num_clusters": 2}, "missing column 'lon'"),
    ("s.csv", "a,b\n0,0\n1,1\n", {"num_clusters": 2}, "need x,y (metres) or lat,lon (degrees)"),
    ("s.csv", "x,y,lat,lon\n0,0,0,0\n", {"num_clusters": 2}, "not both"),
    ("s.csv", "lat,latitude,lon\n0,0,0\n", {"num_clusters": 2}, "names 'lat' twice"),
    ("s.csv", "", {"num_clusters": 2}, "file is empty"),
    ("s.csv", "  \n\n\t\n", {"num_clusters": 2}, "file is empty"),
    ("s.csv", "x,y\n", {"num_clusters": 2}, "no sensors"),
    ("s.csv", b"x,y\n0,0\n\xff\xfe,1\n", {"num_clusters": 2}, "not UTF-8 text (byte 0xff at offset 8)"),
    (
        "s.csv",
        "x,y\n" + "".join(f"{i},{i}\n" for i in range(20)),
        {"num_clusters": 50},
        "more clusters (K=50) than sensors (20)",
    ),
    ("s.csv", "x,y\n0,0\n1,1\n", {}, "give num_clusters"),
    ("s.csv", "x,y\n0,0\n1,1\n", {"num_clusters": 1}, "num_clusters must be >= 2"),
    ("s.csv", "x,y\n0,0\n1,1\n", {"num_clusters": 2.5}, "num_clusters must be an integer"),
    ("s.csv", "x,y,cluster\n0,0,3\n1,1,3\n", {}, "every sensor is in cluster 3; a scenario needs at least 2"),
    (
        "s.csv",
        "x,y,cluster\n0,0,1\n1,1,2\n",
        {"num_clusters": 3},
        "the file defines 2 clusters but num_clusters=3",
    ),
    ("s.csv", "x,y,cluster\n0,0,1\n1,1,2\n", {"balanced": True}, "balanced clustering applies only"),
    ("s.csv", "x,y,cluster\n0,0,1\n1,1,1.5\n", {}, "line 3: column 'cluster' is not an integer: '1.5'"),
    ("s.csv", "x,y,cluster\n0,0,1\n1,1,\n", {}, "line 3: column 'cluster' is empty"),
    ("s.csv", "x,y\n0,0\n1,inf\n", {"num_clusters": 2}, "line 3: column 'y' is infinite"),
    ("s.csv", "x,y\n0,0\n1e300,1\n", {"num_clusters": 2}, "line 3: column 'x' = 1e+300 is out of range"),
    ("s.csv", "x,y\n0,0\n1,1,1\n", {"num_clusters": 2}, "line 3: 3 fields, the header has 2"),
    (
        "s.csv",
        "id,x,y\n99999999999999999999,0,0\n1,1,1\n",
        {"num_clusters": 2},
        "column 'id' is out of range",
    ),
    (
        "s.csv",
        "x,y,data_volume_bits\n0,0,-5\n1,1,1\n",
        {"num_clusters": 2},
        "line 2: column 'data_volume_bits' must be >= 0",
    ),
    (
        "s.csv",
        "lat,lon\n52.5,13.4\n52.5,13.4\n54.5,13.4\n",
        {"num_clusters": 2},
        "line 4: 148.4 km from the sensors' centroid",
    ),
    (
        "s.csv",
        "x,y\n0,0\n1,1\n",
        {"num_clusters": 2, "base_station": (1, "a")},
        "base_station must be two finite",
    ),
    ("s.csv", "x,y\n0,0\n1,1\n", {"num_clusters": 2, "flight_height_m": -1.0}, "flight_height_m must be"),
    ("s.csv", 'x,y\n0,"0\n', {"num_clusters": 2}, "line 2: not valid CSV (unexpected end of data)"),
    # GeoJSON
    ("s.geojson", "{not json", {}, "not valid JSON (line 1"),
    ("s.geojson", "[1, 2]", {}, "must be a GeoJSON FeatureCollection object, got a JSON list"),
    (
        "s.geojson",
        json.dumps({"type": "Feature"}),
        {},
        "GeoJSON type is 'Feature', expected 'FeatureCollection'",
    ),
    ("s.geojson", json.dumps({"type": "FeatureCollection", "features": {}}), {}, "'features' must be a list"),
    ("s.geojson", collection(), {}, "no sensors"),
    (
        "sensors.geojson",
        collection(*[feature(13.4, 52.5, cluster=i % 2) for i in range(3)], feature(13.4, 91.5, cluster=0)),
        {},
        "sensors.geojson feature 4: latitude 91.5 out of range [-90, 90]",
    ),
    (
        "s.geojson",
        collection(
            feature(13.4, 52.5, cluster=0),
            {
                "type": "Feature",
                "properties": {"cluster": 1},
                "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]},
            },
        ),
        {},
        "feature 2: geometry is 'LineString'; only Point features are sensors",
    ),
    (
        "s.geojson",
        collection({"type": "Feature", "geometry": None, "properties": {}}),
        {},
        "feature 1: has no geometry",
    ),
    (
        "s.geojson",
        collection({"type": "Point", "coordinates": [0, 0]}),
        {},
        "feature 1: type is 'Point', expected 'Feature'",
    ),
    (
        "s.geojson",
        collection({"type": "Feature", "geometry": {"type": "Point", "coordinates": [1]}}),
        {},
        "feature 1: Point coordinates must be [lon, lat]",
    ),
    ("s.geojson", collection(feature("13.4", 52.5)), {}, 'feature 1: longitude is not a number: "13.4"'),
    (
        "s.geojson",
        collection(
            feature(13.4, 52.5, id=3, cluster=0),
            feature(13.5, 52.5, id=4, cluster=1),
            feature(13.6, 52.5, id=3, cluster=1),
        ),
        {},
        "duplicate sensor id 3 (features 1 and 3)",
    ),
    (
        "s.geojson",
        collection(feature(13.4, 52.5, id="S1", cluster=0)),
        {},
        "property 'id' is not an integer: \"S1\"",
    ),
    (
        "s.geojson",
        collection(feature(13.4, 52.5, cluster=0), feature(13.5, 52.5)),
        {},
        "feature 2: no 'cluster' while other sensors have one",
    ),
    (
        "s.geojson",
        collection(feature(13.4, 52.5), crs={"type": "name", "properties": {"name": "EPSG:3857"}}),
        {},
        "unsupported crs",
    ),
    (
        "s.geojson",
        collection(feature(13.4, 52.5, kind="base"), feature(13.5, 52.5, kind="base")),
        {},
        "feature 2: a second base-station feature",
    ),
    (
        "s.geojson",
        collection(
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}, "properties": [1]}
        ),
        {},
        "'properties' must be an object or null",
    ),
    (
        "s.geojson",
        collection(feature(13.4, 52.5, cluster=0), feature(13.5, 52.5, cluster=True)),
        {},
        "property 'cluster' is not an integer: true",
    ),
    ("s.geojson", "[" * 100_000, {}, "not valid JSON"),
    ("s.geojson", b'{"type": "\xc3\x28"}', {}, "not UTF-8 text"),
]


@pytest.mark.parametrize(
    "name, content, kwargs, message",
    BAD_FILES,
    ids=[f"{i}-{case[3][:40]}" for i, case in enumerate(BAD_FILES)],
)
def test_malformed_file_gives_its_error(tmp_path, name, content, kwargs, message):
    p = write(tmp_path, name, content)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(SensorImportError) as info:
        import_sensors(p, **kwargs)
    text = str(info.value)
    assert message in text
    assert "\n" not in text and text.startswith(str(p))
    assert isinstance(info.value, ScenarioError) and isinstance(info.value, ValueError)
    assert sorted(os.listdir(tmp_path)) == before  # nothing written


def test_missing_file_is_a_sensor_import_error(tmp_path):
    with pytest.raises(SensorImportError, match="cannot read"):
        import_sensors(tmp_path / "nope.csv", num_clusters=2)


# --------------------------------------------------------------------------------------------- any input


def _import_or_refuse(data: bytes, suffix: str, **kwargs) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"input{suffix}"
        p.write_bytes(data)
        try:
            s = import_sensors(p, **kwargs)
        except SensorImportError:
            return
        assert isinstance(s, Scenario) and s.num_clusters >= 2 and np.all(s.cluster_sizes > 0)


CELLS = st.sampled_from(
    [
        "0",
        "1",
        "-1",
        "2.5",
        "1e3",
        "91",
        "181",
        "nan",
        "inf",
        "-inf",
        "1e400",
        "",
        "abc",
        " 7 ",
        "12.0",
        "-0",
        "1_000",
        "0x10",
        '"3"',
        "1e308",
        "99999999999999999999",
    ]
)
HEADER = st.lists(
    st.sampled_from(["x", "y", "lat", "lon", "latitude", "id", "cluster", "data_volume_bits", "name", ""]),
    min_size=1,
    max_size=5,
)


@st.composite
def csv_like(draw) -> str:
    header = draw(HEADER)
    rows = draw(st.lists(st.lists(CELLS, min_size=len(header) - 1, max_size=len(header) + 1), max_size=8))
    sep = draw(st.sampled_from([",", ";", "\t"]))
    return "\n".join(sep.join(r) for r in [header, *rows]) + draw(st.sampled_from(["", "\n", "\r\n"]))


@st.composite
def geojson_like(draw) -> str:
    number = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-200, 200),
        st.text(max_size=3),
        st.none(),
        st.booleans(),
    )

    def point():
        return {
            "type": draw(st.sampled_from(["Feature", "Point", None])),
            "geometry": draw(
                st.one_of(
                    st.none(),
                    st.fixed_dictionaries(
                        {
                            "type": st.sampled_from(["Point", "LineString", "Polygon"]),
                            "coordinates": st.lists(number, max_size=4),
                        }
                    ),
                )
            ),
            "properties": draw(
                st.one_of(
                    st.none(),
                    st.fixed_dictionaries(
                        {},
                        optional={
                            "id": number,
                            "cluster": number,
                            "data_volume_bits": number,
                            "kind": st.sampled_from(["sensor", "base", "sink", "route", "x"]),
                        },
                    ),
                )
            ),
        }

    features = [point() for _ in range(draw(st.integers(0, 6)))]
    doc = {"type": draw(st.sampled_from(["FeatureCollection", "Feature"])), "features": features}
    if draw(st.booleans()):
        doc["crs"] = draw(st.sampled_from(["local metric, metres", "EPSG:4326", None]))
    return json.dumps(doc)


ANY_INPUT = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@ANY_INPUT
@given(st.text(), st.sampled_from([".csv", ".geojson", ".dat"]), st.sampled_from([None, 2]))
def test_any_text_gives_a_scenario_or_a_sensor_import_error(text, suffix, k):
    _import_or_refuse(text.encode("utf-8", "surrogatepass"), suffix, num_clusters=k)


@ANY_INPUT
@given(st.binary(), st.sampled_from([".csv", ".geojson"]), st.sampled_from([None, 2]))
def test_any_bytes_give_a_scenario_or_a_sensor_import_error(data, suffix, k):
    _import_or_refuse(data, suffix, num_clusters=k)


@ANY_INPUT
@given(csv_like(), st.sampled_from([None, 2, 3]), st.booleans())
def test_csv_like_text_gives_a_scenario_or_a_sensor_import_error(text, k, balanced):
    _import_or_refuse(text.encode("utf-8"), ".csv", num_clusters=k, balanced=balanced)


@ANY_INPUT
@given(geojson_like(), st.sampled_from([None, 2]))
@pytest.mark.slow
def test_geojson_like_text_gives_a_scenario_or_a_sensor_import_error(text, k):
    _import_or_refuse(text.encode("utf-8"), ".geojson", num_clusters=k)
