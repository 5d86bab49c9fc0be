"""Geography: the local frame against PROJ, and a deployment too wide for one frame split by region."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.missions import geo
from core.missions.importers import SensorImportError, import_regions, import_sensors

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("origin", [(48.137, 11.575), (-33.87, 151.21), (69.65, 18.96), (0.0, -179.9)])
def test_local_frame_equals_proj_ellipsoidal_orthographic(origin):
    """``geo.to_local`` is PROJ's ellipsoidal orthographic projection (+proj=ortho, WGS84) at the origin."""
    pyproj = pytest.importorskip("pyproj")
    crs = pyproj.CRS.from_proj4(f"+proj=ortho +lat_0={origin[0]} +lon_0={origin[1]} +ellps=WGS84 +units=m")
    t = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    rng = np.random.default_rng(0)
    lat = origin[0] + rng.uniform(-0.85, 0.85, 5000)
    lon = origin[1] + rng.uniform(-1.2, 1.2, 5000) / max(0.3, np.cos(np.radians(origin[0])))
    lon = (lon + 180) % 360 - 180
    x, y = geo.to_local(lat, lon, origin)
    px, py = t.transform(lon, lat)
    inside = np.hypot(x, y) <= geo.MAX_RADIUS_M
    assert inside.sum() > 1000
    assert np.abs(x - px)[inside].max() < 1e-6 and np.abs(y - py)[inside].max() < 1e-6  # micrometres
    back_lat, back_lon = geo.to_latlon(px, py, origin)
    plon, plat = t.transform(px, py, direction="INVERSE")
    assert np.abs(back_lat - plat)[inside].max() < 1e-11
    dlon = (back_lon - plon + 180) % 360 - 180
    assert np.abs(dlon)[inside].max() < 1e-11


def _wide_csv(tmp_path: Path) -> Path:
    """Sensors in two groups about 190 km apart (near Munich and near Stuttgart), 30 each."""
    rng = np.random.default_rng(4)
    rows = []
    for lat0, lon0 in ((48.14, 11.58), (48.78, 9.18)):
        for _ in range(30):
            rows.append((lat0 + rng.uniform(-0.1, 0.1), lon0 + rng.uniform(-0.15, 0.15)))
    p = tmp_path / "wide.csv"
    p.write_text(
        "id,lat,lon\n" + "".join(f"{i},{float(a)!r},{float(b)!r}\n" for i, (a, b) in enumerate(rows))
    )
    return p


def test_wide_deployment_is_refused_with_an_offer_and_split_on_request(tmp_path):
    p = _wide_csv(tmp_path)
    with pytest.raises(SensorImportError, match="--split-regions"):
        import_sensors(p, num_clusters=6)
    regions = import_regions(p, num_clusters=6)
    assert len(regions) == 2
    assert sorted(len(r.positions) for r in regions) == [30, 30]
    assert sum(r.num_clusters for r in regions) == 6
    ids = sorted(int(i) for r in regions for i in r.node_ids)
    assert ids == list(range(60))
    for r in regions:
        assert np.hypot(*r.positions.T).max() <= geo.MAX_RADIUS_M
        assert r.name.startswith("wide-region")


def test_narrow_deployment_gives_one_scenario(tmp_path):
    p = tmp_path / "narrow.csv"
    rng = np.random.default_rng(1)
    p.write_text(
        "lat,lon\n"
        + "".join(f"{48 + float(a)!r},{11 + float(b)!r}\n" for a, b in rng.uniform(0, 0.1, (20, 2)))
    )
    (scenario,) = import_regions(p, num_clusters=4)
    plain = import_sensors(p, num_clusters=4)
    assert np.allclose(scenario.positions, plain.positions) and scenario.num_clusters == 4


@pytest.mark.slow
def test_cli_import_split_regions_writes_one_file_per_region(tmp_path):
    p = _wide_csv(tmp_path)
    out = tmp_path / "scenario.json"
    base = [sys.executable, "-m", "core", "import", str(p), "--out", str(out), "--clusters", "6"]
    refused = subprocess.run(base, capture_output=True, text=True, cwd=REPO)
    assert refused.returncode == 2 and "--split-regions" in refused.stderr
    proc = subprocess.run(base + ["--split-regions"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "scenario-1.json").exists() and (tmp_path / "scenario-2.json").exists()
    assert proc.stdout.count("region ") == 2
