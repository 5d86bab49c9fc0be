"""``import --launch-sites auto|X,Y;X,Y``: the sites are chosen or given, stored in the scenario and reported;
bad values and launch sites with ``--split-regions`` are refused in one line, with nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.cli import main
from core.missions import geo
from core.missions.importers import METRIC_CRS
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import cluster_reach

ORIGIN = (47.37, 8.54)  # as bench/bench_missions.py


def stations(tmp: Path, width_km: float, depth_km: float, seed: int, n: int = 16) -> Path:
    """``n`` stations uniform over width x depth around ORIGIN, as a lat/lon CSV (bench_missions.stations)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-width_km / 2, width_km / 2, n) * 1000
    y = rng.uniform(-depth_km / 2, depth_km / 2, n) * 1000
    lat, lon = geo.to_latlon(x, y, ORIGIN)
    p = tmp / f"stations-{width_km:g}x{depth_km:g}-s{seed}.csv"
    rows = "".join(f"{i},{float(a)!r},{float(b)!r}\n" for i, (a, b) in enumerate(zip(lat, lon)))
    p.write_text("id,lat,lon\n" + rows)
    return p


def _import(capsys, *args: str) -> tuple[int, str, str]:
    """``python -m core import ...`` in this process: (exit code, stdout, stderr)."""
    try:
        code = main(["import", *args])
    except SystemExit as e:  # argparse's own errors
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("seed", [0, 1])
def test_auto_chooses_sites_that_bring_every_cluster_in_reach(tmp_path, capsys, seed):
    csv = stations(tmp_path, 40.0, 30.0, seed)
    out = tmp_path / "s.json"
    base = [str(csv), "--out", str(out), "--clusters", "4", "--battery-wh", "150"]
    uav = UavParams(battery_wh=150.0)

    # without --launch-sites: a warning that names the clusters out of reach and the way out
    code, stdout, stderr = _import(capsys, *base)
    assert code == 0
    plain = Scenario.load(out)
    far = cluster_reach(plain, uav).out_of_reach
    assert far and plain.launch_sites is None and "launch_sites" not in json.loads(out.read_text())
    assert f"; {len(far)} cluster(s) out of reach on 150 Wh" in stdout
    (warning,) = stderr.strip().splitlines()
    assert warning.startswith(f"warning: {len(far)} cluster(s) out of reach from the base on 120.0 Wh usable")
    assert "--launch-sites auto" in warning

    # with --launch-sites auto: the same deployment with sites, every cluster in reach, no warning
    code, stdout, stderr = _import(capsys, *base, "--launch-sites", "auto")
    assert code == 0 and stderr == ""
    sited = Scenario.load(out)
    assert sited.launch_sites is not None and len(sited.launch_sites) >= 1
    assert sited.positions.tolist() == plain.positions.tolist()
    assert sited.cluster.tolist() == plain.cluster.tolist()
    assert sited.base_station.tolist() == plain.base_station.tolist()
    for p in sited.launch_sites:  # the sites are sensors' positions
        assert np.any(np.all(sited.positions == p, axis=1))
    assert cluster_reach(sited, uav).out_of_reach == ()
    n = len(sited.launch_sites)
    assert f"; {n} launch site(s) chosen so that every cluster is in reach on 150 Wh" in stdout
    assert "; every cluster in reach on 150 Wh" in stdout
    assert len(stdout.strip().splitlines()) == 1


def test_auto_with_a_battery_that_already_reaches_needs_no_site(tmp_path, capsys):
    csv = stations(tmp_path, 10.0, 8.0, 0)
    out = tmp_path / "s.json"
    code, stdout, stderr = _import(
        capsys, str(csv), "--out", str(out), "--clusters", "4", "--launch-sites", "auto"
    )
    assert code == 0 and stderr == ""
    assert "no launch site needed: the base reaches every cluster on 129.96 Wh" in stdout
    assert Scenario.load(out).launch_sites is None


def test_given_sites_are_stored_exactly(tmp_path, capsys):
    csv = stations(tmp_path, 40.0, 30.0, 0)
    out = tmp_path / "s.json"
    code, stdout, stderr = _import(
        capsys, str(csv), "--out", str(out), "--clusters", "4", "--launch-sites", "100,200;300,-50"
    )
    assert code == 0 and stderr == ""
    assert json.loads(out.read_text())["launch_sites"] == [[100.0, 200.0], [300.0, -50.0]]
    assert Scenario.load(out).num_sites == 3
    assert "; 2 launch site(s) given" in stdout
    # a negative X needs the = form; spaces and a trailing ; are fine
    code, _, _ = _import(
        capsys, str(csv), "--out", str(out), "--clusters", "4", "--launch-sites=-5.5,3; 7e3,1e-3;"
    )
    assert code == 0
    assert json.loads(out.read_text())["launch_sites"] == [[-5.5, 3.0], [7000.0, 0.001]]


@pytest.mark.parametrize("value", ["garbage", "1,2;3", "1,2,3", ";", "", "1;2", "x,1"])
def test_bad_sites_exit_2_in_one_line_and_write_nothing(tmp_path, capsys, value):
    csv = stations(tmp_path, 40.0, 30.0, 0)
    out = tmp_path / "s.json"
    code, stdout, stderr = _import(
        capsys, str(csv), "--out", str(out), "--clusters", "4", f"--launch-sites={value}"
    )
    assert code == 2 and stdout == ""
    (line,) = stderr.strip().splitlines()
    assert "--launch-sites" in line and "expected auto, or X,Y;X,Y" in line
    assert not out.exists()


def test_non_finite_sites_and_unservable_clusters_write_nothing(tmp_path, capsys):
    csv = stations(tmp_path, 40.0, 30.0, 0)
    out = tmp_path / "s.json"
    code, _, stderr = _import(capsys, str(csv), "--out", str(out), "--clusters", "4", "--launch-sites=nan,1")
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and "--launch-sites" in stderr
    assert not out.exists()
    # a battery whose climb and hover alone exceed it: no site can serve the clusters
    code, _, stderr = _import(
        capsys,
        str(csv),
        "--out",
        str(out),
        "--clusters",
        "4",
        "--battery-wh",
        "0.5",
        "--launch-sites",
        "auto",
    )
    assert code == 2
    (line,) = stderr.strip().splitlines()
    assert line.startswith("error: --launch-sites auto: cluster ") and "cannot be served" in line
    assert not out.exists()


def _feature(coords, **props) -> dict:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": list(coords)},
        "properties": props,
    }


def test_sites_in_a_geojson_are_kept_and_added_to(tmp_path, capsys):
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 5000, size=(12, 2))
    features = [_feature(p, id=i, cluster=i % 3) for i, p in enumerate(xy.tolist())]
    features += [_feature([0.0, 0.0], kind="base"), _feature([4000.0, 4500.0], kind="launch_site", site=1)]
    p = tmp_path / "sensors.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "crs": METRIC_CRS, "features": features}))
    out = tmp_path / "s.json"
    code, _, stderr = _import(capsys, str(p), "--out", str(out))
    assert code == 0 and stderr == ""
    assert Scenario.load(out).launch_sites.tolist() == [[4000.0, 4500.0]]
    code, stdout, _ = _import(capsys, str(p), "--out", str(out), "--launch-sites", "10,20")
    assert code == 0 and "; 1 launch site(s) given" in stdout
    assert Scenario.load(out).launch_sites.tolist() == [[4000.0, 4500.0], [10.0, 20.0]]


def _two_regions(tmp_path: Path, with_site: bool) -> Path:
    """A lat/lon GeoJSON of two groups of sensors 250 km apart (wider than one local frame allows)."""
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-8000, 8000, 10), 250_000 + rng.uniform(-8000, 8000, 10)])
    y = rng.uniform(-6000, 6000, 20)
    lat, lon = geo.to_latlon(x, y, ORIGIN)
    features = [_feature([float(b), float(a)], id=i) for i, (a, b) in enumerate(zip(lat, lon))]
    if with_site:
        slat, slon = geo.to_latlon(3000.0, 0.0, ORIGIN)
        features.append(_feature([float(slon), float(slat)], kind="launch_site", site=1))
    p = tmp_path / ("wide-site.geojson" if with_site else "wide.geojson")
    p.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return p


def test_split_regions_refuses_the_files_launch_sites(tmp_path, capsys):
    out = tmp_path / "s.json"
    code, stdout, stderr = _import(
        capsys, str(_two_regions(tmp_path, True)), "--out", str(out), "--clusters", "6", "--split-regions"
    )
    assert code == 2 and stdout == ""
    (line,) = stderr.strip().splitlines()
    assert "launch sites cannot be kept when the deployment is split into regions" in line
    assert "--launch-sites auto" in line
    assert not list(tmp_path.glob("s*.json"))
    # the same deployment without them splits, and --launch-sites auto gives each region its own
    code, stdout, stderr = _import(
        capsys,
        str(_two_regions(tmp_path, False)),
        "--out",
        str(out),
        "--clusters",
        "6",
        "--split-regions",
        "--battery-wh",
        "40",
        "--launch-sites",
        "auto",
    )
    assert code == 0, stderr
    written = sorted(tmp_path.glob("s-*.json"))
    assert [w.name for w in written] == ["s-1.json", "s-2.json"]
    for w in written:
        region = Scenario.load(w)
        assert cluster_reach(region, UavParams(battery_wh=40.0)).out_of_reach == ()
    assert stdout.count("launch site") >= 1 and stdout.count("every cluster in reach on 40 Wh") == 2
