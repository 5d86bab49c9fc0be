"""The solve and import options of battery, fleet, radio range and sensor weight, end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=REPO)


@pytest.mark.slow
def test_paper_scale_with_default_battery_says_one_sortie_and_the_share_used(tmp_path):
    out = tmp_path / "r.json"
    proc = run("solve", "paper", "--algo", "reference", "--time-limit", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    (sortie,) = doc["sorties"]
    assert doc["feasible"] and sortie["tour"] == doc["tour"]
    share = round(100 * sortie["battery_used"])
    assert f"1 sortie, {share} % of a 129.96 Wh battery (limit 80 %)" in proc.stdout


@pytest.mark.slow
def test_small_battery_and_fleet_give_sorties_that_each_fit(tmp_path):
    out = tmp_path / "r.json"
    args = "solve paper --algo reference --time-limit 1 --battery-wh 100 --reserve 10 --uavs 3"
    proc = run(*args.split(), "--objective", "makespan", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["uavs"] == 3 and doc["objective"] == "makespan" and doc["uav"]["reserve_percent"] == 10
    assert len({s["uav"] for s in doc["sorties"]}) >= 2 and doc["feasible"]
    assert all(s["battery_used"] <= 0.9 for s in doc["sorties"])
    assert "by " in proc.stdout and "UAVs" in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["--reserve", "100"], "below 100"),
        (["--battery-wh", "-3"], "must be > 0"),
        (["--uavs", "0"], "must be >= 1"),
        (["--sensor-weight", "nan"], ">= 0"),
        (["--radio-range", "100"], "no node reaches all members of cluster"),
    ],
)
@pytest.mark.slow
def test_bad_values_end_in_one_line(args, message):
    proc = run("solve", "paper", "--algo", "reference", "--time-limit", "0.5", *args)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr


def test_import_reports_clusters_without_a_sink_candidate(tmp_path):
    from core.model.scenario import paper_scenario

    s = paper_scenario(0)
    csv = tmp_path / "s.csv"
    rows = zip(s.node_ids.tolist(), s.positions.tolist(), s.cluster.tolist())
    csv.write_text("id,x,y,cluster\n" + "".join(f"{i},{x!r},{y!r},{c}\n" for i, (x, y), c in rows))
    out = tmp_path / "scenario.json"
    ok = run("import", str(csv), "--out", str(out), "--radio-range", "500")
    assert ok.returncode == 0 and "0 cluster(s) without a candidate" in ok.stdout and not ok.stderr
    tight = run("import", str(csv), "--out", str(out), "--radio-range", "460")
    assert tight.returncode == 0 and "1 cluster(s) without a candidate" in tight.stdout
    assert "needs 468 m" in tight.stderr


def _spread_paper(tmp_path, scale: float = 4.0) -> tuple[Path, object]:
    """The paper's seed-0 deployment stretched ``scale`` times, as a scenario JSON and a metric CSV."""
    import dataclasses

    from core.model.scenario import paper_scenario

    s = paper_scenario(0)
    s = dataclasses.replace(s, positions=s.positions * scale, base_station=s.base_station * scale)
    path = tmp_path / "spread.json"
    s.save(path)
    return path, s


@pytest.mark.slow
def test_solve_names_the_clusters_out_of_reach_and_the_battery_that_reaches_them(tmp_path):
    from core.model.params import UavParams
    from core.model.sorties import cluster_reach

    path, scenario = _spread_paper(tmp_path)
    proc = run("solve", str(path), "--algo", "reference", "--time-limit", "0.5", "--battery-wh", "150")
    assert proc.returncode == 0, proc.stderr
    reach = cluster_reach(scenario, UavParams(battery_wh=150.0))
    assert "OVER THE USABLE BATTERY" in proc.stdout
    assert f"warning: {len(reach.out_of_reach)} cluster(s) out of reach from the base" in proc.stderr
    assert f"at least {np.ceil(reach.min_battery_wh):.0f} Wh at 20 % reserve (--battery-wh)" in proc.stderr
    fits = run("solve", str(path), "--algo", "reference", "--time-limit", "0.5", "--battery-wh", "400")
    assert fits.returncode == 0 and not fits.stderr and "OVER" not in fits.stdout


@pytest.mark.slow
def test_import_with_a_battery_reports_whether_one_base_reaches_every_cluster(tmp_path):
    _, s = _spread_paper(tmp_path)
    csv = tmp_path / "s.csv"
    rows = zip(s.node_ids.tolist(), s.positions.tolist(), s.cluster.tolist())
    csv.write_text("id,x,y,cluster\n" + "".join(f"{i},{x!r},{y!r},{c}\n" for i, (x, y), c in rows))
    out = tmp_path / "scenario.json"
    where = "--base=" + ",".join(f"{float(v)!r}" for v in s.base_station)
    base = ["import", str(csv), "--out", str(out), where]
    short = run(*base, "--battery-wh", "150")
    assert short.returncode == 0 and "cluster(s) out of reach on 150 Wh" in short.stdout
    assert "one base reaches every cluster only with a battery of at least 315 Wh" in short.stderr
    big = run(*base, "--battery-wh", "400", "--reserve", "10")
    assert big.returncode == 0 and not big.stderr
    from core.model.params import UavParams
    from core.model.scenario import Scenario
    from core.model.sorties import cluster_reach

    need = cluster_reach(Scenario.load(out), UavParams(battery_wh=400.0)).need_j.max() / 3600
    assert f"every cluster in reach on 400 Wh (the farthest needs {need:.1f} of 360.0 Wh usable)" in (
        big.stdout
    )
    plain = run(*base)
    assert "reach" not in plain.stdout and not plain.stderr
