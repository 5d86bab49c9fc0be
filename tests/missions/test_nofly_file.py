"""No-fly zones from a GeoJSON file: metres or lon/lat into the scenario frame, the one-line errors, and the
``--no-fly`` option of ``solve`` and ``import``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.missions import geo
from core.missions.zones import NoFlyFileError, load_no_fly, with_no_fly
from core.model.scenario import Scenario, paper_scenario
from core.results import check_route

REPO = Path(__file__).resolve().parents[2]
SQUARE = [[3000.0, 300.0], [3300.0, 300.0], [3300.0, 1700.0], [3000.0, 1700.0], [3000.0, 300.0]]


def _collection(*geometries, **extra) -> dict:
    feats = [
        {"type": "Feature", "properties": {"name": f"z{i}"}, "geometry": g} for i, g in enumerate(geometries)
    ]
    return {"type": "FeatureCollection", **extra, "features": feats}


def _write(path: Path, doc) -> Path:
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def test_metric_polygon_and_multipolygon(tmp_path):
    f = _write(
        tmp_path / "z.geojson",
        _collection(
            {"type": "Polygon", "coordinates": [SQUARE]},
            {
                "type": "MultiPolygon",
                "coordinates": [[[[0, 0], [10, 0], [0, 10]]], [[[50, 50], [60, 50], [50, 60]]]],
            },
        ),
    )
    zones = load_no_fly(f, None, clearance_m=1.5)
    assert zones.names == ("z0", "z1 (part 1)", "z1 (part 2)") and zones.clearance_m == 1.5
    assert np.array_equal(zones.polygons[0], np.array(SQUARE[:-1]))


def test_lon_lat_go_into_the_scenario_frame(tmp_path):
    origin = (48.85, 2.35)
    xy = np.array(SQUARE)
    lat, lon = geo.to_latlon(xy[:, 0], xy[:, 1], origin)
    ring = np.column_stack([lon, lat]).tolist()
    f = _write(tmp_path / "z.geojson", _collection({"type": "Polygon", "coordinates": [ring]}))
    zones = load_no_fly(f, origin)
    assert np.allclose(zones.polygons[0], xy[:-1], atol=1e-6)
    # The same file for a metric-only scenario is read as metres (and is then a tiny zone near 0).
    assert np.abs(load_no_fly(f, None).polygons[0]).max() < 100
    # A metric collection says so; it is metres even for a geo-referenced scenario.
    metric = _write(
        tmp_path / "m.geojson",
        _collection({"type": "Polygon", "coordinates": [SQUARE]}, crs="local metric, metres"),
    )
    assert np.array_equal(load_no_fly(metric, origin).polygons[0], xy[:-1])


@pytest.mark.parametrize(
    "doc, message",
    [
        ("{", "not valid JSON"),
        ({"type": "Feature"}, "expected a GeoJSON FeatureCollection"),
        ({"type": "FeatureCollection", "features": []}, "'features' must be a non-empty list"),
        (_collection({"type": "Point", "coordinates": [0, 0]}), "feature 1: geometry type is 'Point'"),
        (
            _collection({"type": "Polygon", "coordinates": [[[0, 0], [1, "a"], [0, 1]]]}),
            "feature 1: position 1",
        ),
        (
            _collection({"type": "Polygon", "coordinates": [[[0, 0], [1, 0]]]}),
            "z0: a polygon needs at least 3",
        ),
        (
            _collection({"type": "Polygon", "coordinates": [[[0, 0], [2, 2], [2, 0], [0, 2]]]}),
            "z0: the polygon intersects itself",
        ),
        (_collection({"type": "Polygon", "coordinates": [SQUARE]}, crs={"x": 1}), "unsupported crs"),
    ],
)
def test_bad_files_are_refused_naming_the_file(tmp_path, doc, message):
    f = _write(tmp_path / "bad.geojson", doc)
    with pytest.raises(NoFlyFileError, match=message) as e:
        load_no_fly(f, None)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


def test_lon_lat_out_of_range_for_a_geo_scenario(tmp_path):
    f = _write(tmp_path / "z.geojson", _collection({"type": "Polygon", "coordinates": [SQUARE]}))
    with pytest.raises(NoFlyFileError, match="not a \\[lon, lat\\]"):
        load_no_fly(f, (10.0, 10.0))


def test_with_no_fly_names_the_file_when_the_scenario_refuses(tmp_path):
    s = paper_scenario(0)
    b = s.base_station
    box = [[b[0] - 1, b[1] - 1], [b[0] + 1, b[1] - 1], [b[0] + 1, b[1] + 1], [b[0] - 1, b[1] + 1]]
    f = _write(tmp_path / "z.geojson", _collection({"type": "Polygon", "coordinates": [box]}))
    with pytest.raises(NoFlyFileError, match="the base station lies inside no-fly zone 'z0'") as e:
        with_no_fly(s, f)
    assert str(f) in str(e.value)


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=REPO)


@pytest.mark.slow
def test_solve_and_import_take_no_fly(tmp_path):
    zones = _write(tmp_path / "z.geojson", _collection({"type": "Polygon", "coordinates": [SQUARE]}))
    out = tmp_path / "r.json"
    proc = run(
        "solve",
        "paper",
        "--algo",
        "reference",
        "--time-limit",
        "1",
        "--no-fly",
        str(zones),
        "--out",
        str(out),
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    scenario = Scenario.from_dict(doc["scenario"])
    assert scenario.no_fly is not None and scenario.no_fly.names == ("z0",)
    heads, order = check_route(doc, scenario, "r.json")
    assert doc["tour_length"] == pytest.approx(scenario.tour_length(heads, order))  # the detoured lengths
    assert scenario.tour_length(heads, order) > paper_scenario(0).tour_length(heads, order)
    bad = run("solve", "paper", "--algo", "reference", "--no-fly", str(tmp_path / "missing.geojson"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "cannot read" in bad.stderr
    # import: a CSV of sensors in metres, the zone over none of them.
    rng = np.random.default_rng(0)
    csv = tmp_path / "s.csv"
    pts = np.vstack([rng.uniform(0, 2500, (30, 2)), rng.uniform(3800, 6000, (30, 2))])
    csv.write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in pts) + "\n")
    scen = tmp_path / "s.json"
    proc = run("import", str(csv), "--out", str(scen), "--clusters", "4", "--no-fly", str(zones))
    assert proc.returncode == 0, proc.stderr
    assert "1 no-fly zone(s) (0 sensor(s) inside, never sinks)" in proc.stdout
    assert Scenario.load(scen).no_fly.polygons[0].shape == (4, 2)
