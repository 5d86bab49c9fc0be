"""The solve and import options of battery, fleet, radio range and sensor weight, end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=REPO)


def test_paper_scale_with_default_battery_says_one_sortie_and_the_share_used(tmp_path):
    out = tmp_path / "r.json"
    proc = run("solve", "paper", "--algo", "reference", "--time-limit", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    (sortie,) = doc["sorties"]
    assert doc["feasible"] and sortie["tour"] == doc["tour"]
    share = round(100 * sortie["battery_used"])
    assert f"1 sortie, {share} % of a 129.96 Wh battery (limit 80 %)" in proc.stdout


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
