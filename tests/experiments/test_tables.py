"""Tables and curves of the experiments on synthetic results: exact numbers, definitions, decimation."""

from __future__ import annotations

import csv
import dataclasses
import io
import math

import numpy as np
import pytest

from core.experiments import figures, tables
from core.experiments.protocol import TABLES, TableProtocol
from core.experiments.tables import ReferenceSummary, RunSummary
from core.game.events import route_energy
from core.model.params import ScenarioParams, UavParams
from core.model.scenario import generate_scenario

PROTOCOL = TableProtocol("table2", "Table 2 (synthetic)", "gf-dqn", "dqn", (0.004, 0.0004))


def run(
    algo: str, instance: str, average: float, best: float, lr: float = 0.004, seed: int = 0
) -> RunSummary:
    return RunSummary(
        algo=algo,
        learning_rate_nop=lr,
        instance=instance,
        seed=seed,
        average_energy_j=float(average),
        best_energy_j=float(best),
        wall_s=10.0,
        train_wall_s=8.0,
        env_steps=800,
        nop_epochs=100,
        num_clusters=20,
    )


RUNS = [
    run("dqn", "a", 200_000, 180_000, seed=0),
    run("dqn", "b", 220_000, 190_000, seed=1),
    run("gf-dqn", "a", 150_000, 120_000, seed=0),
    run("gf-dqn", "b", 160_000, 140_000, seed=1),
]
REFS = [
    ReferenceSummary("a", 0, 100_000.0, 110_000.0, 1.0),
    ReferenceSummary("b", 1, 120_000.0, 130_000.0, 1.0),
]


def test_comparison_rows_follow_the_definitions_exactly():
    row, empty = tables.comparison_rows(PROTOCOL, RUNS, REFS)
    assert row.seeds == 2
    assert (row.baseline_average.mean, row.baseline_average.n) == (210_000, 2)
    assert row.baseline_average.std == pytest.approx(math.sqrt(2) * 10_000, rel=1e-12)
    assert row.method_average.mean == 155_000
    assert row.method_average.std == pytest.approx(math.sqrt(2) * 5_000, rel=1e-12)
    assert row.average_conserving_percent == pytest.approx((210_000 - 155_000) / 210_000 * 100, rel=1e-12)
    assert row.best_conserving_percent == pytest.approx((185_000 - 130_000) / 185_000 * 100, rel=1e-12)
    assert row.reference.mean == 110_000 and row.central.mean == 120_000
    # Gaps per seed (same instance), then the mean over seeds.
    assert row.baseline_average_gap_percent == pytest.approx((100 + 100 * 100_000 / 120_000) / 2, rel=1e-12)
    assert row.method_best_gap_percent == pytest.approx((20 + 100 * 20_000 / 120_000) / 2, rel=1e-12)
    assert empty.seeds == 0 and math.isnan(empty.baseline_average.mean)


def test_comparison_markdown_has_the_papers_columns_and_exact_cells():
    text = tables.comparison_markdown(PROTOCOL, tables.comparison_rows(PROTOCOL, RUNS, REFS), note="2 seeds.")
    lines = text.splitlines()
    header = lines[2]
    for column in (
        "Avg DQN",
        "Avg G-F DQN (ours)",
        "Energy Conserving (%)",
        "Best DQN",
        "Best G-F DQN (ours)",
        "PyVRP reference",
        "Central sinks, optimal order",
        "Gap best G-F DQN (%)",
    ):
        assert column in header
    assert lines[4] == (
        "| 0.004 | 2.10 ± 0.14 | 1.55 ± 0.07 | 26.19 | 1.85 ± 0.07 | 1.30 ± 0.14 | 29.73 "
        "| 1.10 ± 0.14 | 1.20 ± 0.14 | 91.67 | 41.67 | 69.17 | 18.33 |"
    )
    assert lines[5] == "| 0.0004 | " + " | ".join(["—"] * 12) + " |"
    assert "last 10% of the run's NOP epochs" in text and "lowest-energy route found in the run" in text
    assert "saves another 8.33% (1.10)" in text
    assert text.rstrip().endswith("2 seeds.")


def test_comparison_csv_is_full_precision_and_blank_where_undefined():
    rows = list(
        csv.DictReader(
            io.StringIO(tables.comparison_csv(PROTOCOL, tables.comparison_rows(PROTOCOL, RUNS, REFS)))
        )
    )
    assert list(rows[0]) == list(tables.COMPARISON_CSV_COLUMNS)
    first, second = rows
    assert float(first["learning_rate_nop"]) == 0.004 and first["seeds"] == "2"
    assert float(first["baseline_average_energy_j_mean"]) == 210_000.0
    assert float(first["method_best_energy_j_std"]) == np.std([120_000, 140_000], ddof=1)
    assert float(first["average_energy_conserving_percent"]) == (210_000 - 155_000) / 210_000 * 100
    assert float(first["central_optimal_order_energy_j_mean"]) == 120_000.0
    assert second["baseline_average_energy_j_mean"] == "" and second["seeds"] == "0"


def test_one_seed_has_no_std_and_the_runs_csv_lists_every_run():
    one = tables.comparison_rows(PROTOCOL, RUNS[::2], REFS[:1])[0]
    assert math.isnan(one.method_best.std)
    assert one.method_best.format(1e5) == "1.20"
    lines = tables.runs_csv(RUNS, REFS).splitlines()
    assert len(lines) == 1 + len(RUNS)
    assert lines[0].startswith("algo,learning_rate_nop,instance,seed,average_energy_j,best_energy_j")
    assert lines[1].startswith("dqn,0.004,a,0,200000.0,180000.0") and lines[1].endswith(",100000.0,110000.0")


def test_scaling_rows_and_markdown():
    runs = [
        dataclasses.replace(
            run("gf-dueling", f"K{k}-{s}", 2e5, 1e5 * (1 + s / 10), seed=s),
            num_clusters=k,
            wall_s=k * 1.0 + s,
        )
        for k in (10, 20)
        for s in (0, 1)
    ]
    refs = [ReferenceSummary(f"K{k}-{s}", s, 1e5, 1.1e5, 2.0) for k in (10, 20) for s in (0, 1)]
    rows = tables.scaling_rows(runs, refs, ["gf-dueling", "dueling"], {10: 7.0, 20: 14.0}, {10: 100, 20: 200})
    assert [(r.num_clusters, r.algo) for r in rows] == [(10, "gf-dueling"), (20, "gf-dueling")]
    assert rows[1].wall_s.mean == 20.5 and rows[1].steps_per_s.mean == 100.0
    assert rows[0].best_gap_percent == pytest.approx(5.0)
    text = tables.scaling_markdown(rows)
    assert (
        "| 20 | 200 | 14.0 | G-F Dueling | 20.5 ± 0.7 | 100 ± 0 | 100 ± 0 | 1.05 ± 0.07 | 2.00 ± 0.00 | 5.00 "
        "| 100.00 | 1.00 ± 0.00 | 2.0 ± 0.0 |" in text
    )
    assert tables.scaling_csv(rows).splitlines()[0] == ",".join(tables.SCALING_CSV_COLUMNS)


# ------------------------------------------------------------------------------------------- from histories


@pytest.fixture(scope="module")
def scenario():
    return generate_scenario(ScenarioParams(num_sensors=12, num_clusters=4), np.random.default_rng(0))


def fake_result(
    scenario,
    lengths: np.ndarray,
    greedy: np.ndarray,
    best: np.ndarray,
    algo: str = "gf-dqn",
    lr: float = 0.004,
    instance: str = "x",
    chp_rows: int = 3,
) -> dict:
    """A training result document with CHP rows first, then one NOP row per epoch."""
    n = len(lengths)
    partner = [0.0] * chp_rows + [1.0] * n
    pad = [float(lengths[0])] * chp_rows
    return {
        "kind": "train",
        "algo": algo,
        "learning_rate_nop": lr,
        "instance": instance,
        "seed": 0,
        "energy_j": float(route_energy(scenario, UavParams(), float(best.min()))),
        "wall_s": 1.0,
        "train_wall_s": 1.0,
        "env_steps": 10,
        "nop_epochs": n,
        "cluster_ids": list(range(4)),
        "scenario": scenario.to_dict(),
        "uav": dataclasses.asdict(UavParams()),
        "history": {
            "partner": partner,
            "tour_length": pad + list(map(float, lengths)),
            "greedy_tour_length": pad + list(map(float, greedy)),
            "best_tour_length": pad + list(map(float, best)),
        },
    }


def test_average_is_the_greedy_route_over_the_last_tenth_of_nop_epochs(scenario):
    n = 25  # last ceil(2.5) = 3 NOP epochs
    greedy = np.arange(1000.0, 1000.0 + n)
    doc = fake_result(scenario, greedy + 500, greedy, np.minimum.accumulate(greedy))
    s = tables.run_summary(doc)
    expected = np.mean(route_energy(scenario, UavParams(), greedy[-3:]))
    assert s.average_energy_j == pytest.approx(expected, rel=1e-12)
    assert s.best_energy_j == doc["energy_j"]
    assert tables.average_energy(np.array([5.0])) == 5.0 and math.isnan(tables.average_energy(np.array([])))


def test_epoch_curve_is_decimated_to_1000_points_and_keeps_the_values(scenario):
    rng = np.random.default_rng(1)
    long = rng.uniform(1000, 2000, 4000)
    short = rng.uniform(1000, 2000, 2500)  # stopped early (equilibrium): its last values carry on
    docs = [fake_result(scenario, x, x, np.minimum.accumulate(x)) for x in (long, short)]
    curve = figures.epoch_curve(docs)
    assert len(curve.epoch) == 1000 and curve.epoch[-1] == 4000 and curve.seeds == 2

    def energy(v):
        return np.asarray(route_energy(scenario, UavParams(), v))

    # First bin = epochs 1..4: route averaged over the bin, best so far at its end.
    both_route = [energy(long[:4]).mean(), energy(short[:4]).mean()]
    assert curve.route_mean[0] == pytest.approx(np.mean(both_route), rel=1e-12)
    assert curve.route_std[0] == pytest.approx(np.std(both_route, ddof=1), rel=1e-12)
    best_end = [energy(long.min()), energy(short.min())]
    assert curve.best_mean[-1] == pytest.approx(np.mean(best_end), rel=1e-12)
    assert np.all(np.diff(curve.best_mean) <= 1e-9)
    few = figures.epoch_curve([fake_result(scenario, long[:50], long[:50], np.minimum.accumulate(long[:50]))])
    assert len(few.epoch) == 50 and np.all(few.best_std == 0)


def test_comparison_figure_has_a_panel_per_learning_rate_and_reference_lines(scenario):
    x = np.linspace(2000, 1000, 40)
    protocol = TABLES["table3"]
    docs = [
        fake_result(scenario, x * f, x * f, x * f, algo=a, lr=lr, instance=f"i{s}")
        for a, f in (("dueling", 1.2), ("gf-dueling", 1.0))
        for lr in protocol.learning_rates
        for s in (0, 1)
    ]
    refs = [ReferenceSummary(f"i{s}", s, 1e5, 1.1e5, 1.0) for s in (0, 1)]
    fig = figures.comparison_figure(protocol, docs, refs)
    names = {t.name for t in fig.data if t.name}
    assert {
        "G-F Dueling: best so far",
        "Dueling: epoch route",
        "PyVRP reference",
        "central sinks, optimal order (PyVRP)",
    } <= names
    assert len(fig.layout.annotations) == 3  # one titled panel per learning rate
    assert all(len(t.x) <= 2 * figures.MAX_POINTS for t in fig.data)


def test_experiments_play_the_papers_method_unless_local_search_is_asked_for():
    import argparse

    from core.cli.experiment import build_jobs

    def games(*flags):
        ns = argparse.Namespace(
            name="table3",
            seeds=1,
            epochs=10,
            ref_time_limit=1.0,
            clusters=None,
            local_search="--local-search" in flags,
        )
        return {j.game for j in build_jobs(ns) if j.kind == "train"}

    (paper,) = games()
    assert not paper.local_search and not paper.restart_at_equilibrium and paper.nop_epochs == 10
    (default,) = games("--local-search")
    assert default.local_search and default.restart_at_equilibrium
