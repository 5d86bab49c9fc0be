"""``python -m core solve`` end to end, and its one-line errors."""

import json
import subprocess
import sys
from dataclasses import replace

import pytest

from core.model.params import GameParams
from core.solve import load_instance, solve


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.mark.slow
def test_solve_paper_end_to_end(tmp_path):
    out = tmp_path / "result.json"
    p = _cli(
        "solve",
        "paper",
        "--algo",
        "gf-dueling",
        "--seed",
        "0",
        "--epochs",
        "32",
        "--rounds",
        "1",
        "--out",
        str(out),
    )
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    for key in (
        "instance",
        "algo",
        "seed",
        "heads",
        "tour",
        "tour_length",
        "energy_j",
        "wall_s",
        "epochs",
        "equilibrium",
    ):
        assert key in doc
    assert doc["instance"] == "paper" and doc["algo"] == "gf-dueling" and len(doc["heads"]) == 20
    assert sorted(doc["tour"]) == sorted(doc["heads"])
    scenario = load_instance("paper", 0)
    ids = list(scenario.node_ids)
    heads = [ids.index(h) for h in doc["heads"]]
    order = [list(scenario.cluster_ids).index(c) for c in doc["order"]]
    assert doc["tour_length"] == pytest.approx(scenario.tour_length(heads, order))
    assert doc["energy_j"] > 0 and doc["epochs"] >= 32


@pytest.mark.slow
def test_gtsplib_ids_are_one_based(instances_dir, tmp_path):
    out = tmp_path / "r.json"
    p = _cli(
        "solve", str(instances_dir / "11eil51.gtsp"), "--algo", "dueling", "--epochs", "32", "--out", str(out)
    )
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    assert min(doc["tour"]) >= 1 and max(doc["tour"]) <= 51 and len(doc["tour"]) == 11
    assert doc["tour_length"] == int(doc["tour_length"])  # EUC_2D distances are integers


def test_identical_seeds_identical_results(tiny_scenario):
    # Two rounds with short CHP phases: every learner, the local search and a restart still play.
    game = GameParams(nop_epochs=64, rounds=2, chp_max_epochs=60, chp_patience=20)
    a = solve(tiny_scenario, "gf-dqn", 3, game=game)
    b = solve(tiny_scenario, "gf-dqn", 3, game=game)
    assert a.tour == b.tour and a.tour_length == b.tour_length
    assert replace(a.training, train_wall_s=0.0) == replace(b.training, train_wall_s=0.0)


@pytest.mark.parametrize(
    "args,word",
    [
        (["solve", "missing.json", "--algo", "dqn"], "no such file"),
        (["solve", "paper", "--algo", "ppo"], "invalid choice"),
        (["solve", "paper", "--algo", "dqn", "--epochs", "0"], "must be >= 1"),
        (["solve", "paper", "--algo", "dqn", "--bogus"], "unrecognized arguments"),
        (["solve", "paper", "--algo", "dqn", "--lr-nop", "nan"], "must be > 0"),
    ],
)
def test_bad_options_one_line(args, word):
    p = _cli(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert word in p.stderr and "Traceback" not in p.stderr
    assert len([ln for ln in lines if not ln.startswith("usage:") and not ln.startswith("  ")]) == 1


@pytest.mark.parametrize(
    "content,word",
    [
        (
            "NAME : x\nTYPE : GTSP\nDIMENSION : 3\nGTSP_SETS : 2\nEDGE_WEIGHT_TYPE : EUC_2D\n"
            "NODE_COORD_SECTION\n"
            "1 0 0\n2 1 nan\n3 2 2\nGTSP_SET_SECTION\n1 1 -1\n2 2 3 -1\nEOF\n",
            "",
        ),
        (
            "NAME : x\nTYPE : GTSP\nDIMENSION : 3\nGTSP_SETS : 2\nEDGE_WEIGHT_TYPE : EUC_2D\n"
            "NODE_COORD_SECTION\n"
            "1 0 0\n2 1 1\n3 2 2\nGTSP_SET_SECTION\n1 1 2 -1\n2 2 3 -1\nEOF\n",
            "",
        ),
        ("NAME : x\nTYPE : GTSP\nDIMENSION : 3\nGTSP_SETS : 2\nEDGE_WEIGHT_TYPE : EUC_2D\n", ""),
        ('{"sensors": [{"id": 1, "x": 0, "y": 0, "cluster": 0}]}', "at least 2 clusters"),
    ],
)
def test_bad_files_one_line(tmp_path, content, word):
    path = tmp_path / ("bad.json" if content.startswith("{") else "bad.gtsp")
    path.write_text(content)
    p = _cli("solve", str(path), "--algo", "dqn", "--epochs", "16")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.startswith("error: ") and len(p.stderr.strip().splitlines()) == 1
    assert word in p.stderr
