"""Tables 2-3 and the scaling table from job results: summaries, aggregation, Markdown and CSV.

Definitions (also written under every Markdown table, ``DEFINITIONS``):

* **average energy** of a run: the mean, over the last 10 % of the run's NOP epochs (at least one), of the
  energy E_total (eq 1) of the route the trained agents fly greedily at that epoch (the CHP's current sinks,
  the NOP's greedy order: history column ``greedy_tour_length``). It is the typical route the agent flies
  at the end of training, the paper's "average energy consumption".
* **best energy** of a run: the energy of the lowest-energy route found anywhere in the run (exploration
  routes included), i.e. the route the solver returns (``energy_j`` of the result).
* Over seeds: mean +- sample standard deviation (ddof = 1; none with one seed).
* **Energy Conserving (%)** = (baseline - G-F) / baseline * 100, on the means over seeds.
* **PyVRP reference**: PyVRP's near-optimal GTSP tour (free sink choice) on the same instance;
  **central sinks, optimal order**: PyVRP's tour through the central nodes, the best the baselines could do.
* **gap (%)** = (method - reference) / reference * 100 per seed (same instance), then the mean over seeds.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from core.algorithms import algorithm
from core.experiments.protocol import TableProtocol
from core.game.events import route_energy
from core.model.energy import energy_conserving_percent
from core.model.params import UavParams
from core.model.scenario import Scenario

AVERAGE_FRACTION = 0.1
"""Share of a run's last NOP epochs over which its average energy is taken."""
ENERGY_UNIT = 1e5
"""Markdown tables show energies in 10^5 J, like the paper."""

DEFINITIONS = (
    "Energies in 10^5 J (E_total, eq 1), mean ± sample std over seeds. "
    "*Average*: per run, the mean energy of the greedy route (CHP's current sinks, NOP's greedy order) over "
    "the last 10% of the run's NOP epochs. *Best*: per run, the lowest-energy route found in the run. "
    "*Energy Conserving (%)* = (baseline − G-F) / baseline × 100 on the means. *PyVRP reference*: PyVRP's "
    "near-optimal GTSP tour of the same instance (free sink choice); *central sinks, optimal order*: PyVRP's "
    "tour through the central nodes (the best a central-sink baseline can reach). *Gap (%)* = (method − "
    "reference) / reference × 100 per seed, mean over seeds."
)


# ---------------------------------------------------------------------------------------------- one run


@dataclass(frozen=True)
class RunSummary:
    """The figures of one training run that the tables use."""

    algo: str
    learning_rate_nop: float
    instance: str
    """Instance label (``paper-seed3``): runs and references on the same instance are paired by it."""
    seed: int
    average_energy_j: float
    best_energy_j: float
    wall_s: float
    """Wall time of the whole ``solve`` call (s)."""
    train_wall_s: float
    env_steps: int
    nop_epochs: int
    num_clusters: int

    @property
    def steps_per_s(self) -> float:
        return self.env_steps / self.train_wall_s if self.train_wall_s > 0 else math.nan


@dataclass(frozen=True)
class ReferenceSummary:
    """The two PyVRP references of one instance."""

    instance: str
    seed: int
    reference_energy_j: float
    central_energy_j: float
    reference_wall_s: float


def nop_energies(result: dict[str, Any], column: str) -> np.ndarray:
    """(n,) energy (J) of history ``column`` (a tour-length column) at each of the run's n NOP epochs."""
    history = result["history"]
    partner = np.asarray(history["partner"], dtype=float)
    lengths = np.asarray(history[column], dtype=float)[partner == 1]
    scenario = Scenario.from_dict(result["scenario"])
    return np.asarray(route_energy(scenario, UavParams(**result["uav"]), lengths), dtype=float)


def average_energy(greedy_energies: np.ndarray, fraction: float = AVERAGE_FRACTION) -> float:
    """Mean of the last ``ceil(fraction * n)`` (at least 1) of the n per-epoch energies."""
    e = np.asarray(greedy_energies, dtype=float)
    if e.size == 0:
        return math.nan
    m = max(1, math.ceil(fraction * e.size))
    return float(e[-m:].mean())


def run_summary(result: dict[str, Any]) -> RunSummary:
    """Summarise a training job's result document (``solve(..., keep_history=True)``)."""
    return RunSummary(
        algo=result["algo"],
        learning_rate_nop=float(result["learning_rate_nop"]),
        instance=result["instance"],
        seed=int(result["seed"]),
        average_energy_j=average_energy(nop_energies(result, "greedy_tour_length")),
        best_energy_j=float(result["energy_j"]),
        wall_s=float(result["wall_s"]),
        train_wall_s=float(result["train_wall_s"]),
        env_steps=int(result["env_steps"]),
        nop_epochs=int(result["nop_epochs"]),
        num_clusters=len(result["cluster_ids"]),
    )


def reference_summary(result: dict[str, Any]) -> ReferenceSummary:
    return ReferenceSummary(
        instance=result["instance"],
        seed=int(result["seed"]),
        reference_energy_j=float(result["reference"]["energy_j"]),
        central_energy_j=float(result["central"]["energy_j"]),
        reference_wall_s=float(result["reference"]["wall_s"]),
    )


def summarize(results: Iterable[dict[str, Any]]) -> tuple[list[RunSummary], list[ReferenceSummary]]:
    """Split job results into run and reference summaries."""
    runs: list[RunSummary] = []
    refs: list[ReferenceSummary] = []
    for r in results:
        if r.get("kind") == "reference":
            refs.append(reference_summary(r))
        else:
            runs.append(run_summary(r))
    return runs, refs


# ---------------------------------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class MeanStd:
    """Mean and sample standard deviation (ddof = 1; nan with fewer than two values) of n values."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> MeanStd:
        v = np.asarray(list(values), dtype=float)
        if v.size == 0:
            return cls(math.nan, math.nan, 0)
        return cls(float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan, int(v.size))

    def format(self, scale: float = 1.0, digits: int = 2) -> str:
        if not math.isfinite(self.mean):
            return "—"
        text = f"{self.mean / scale:.{digits}f}"
        return text if not math.isfinite(self.std) else f"{text} ± {self.std / scale:.{digits}f}"


def gap_percent(value: float, reference: float) -> float:
    """(value - reference) / reference * 100."""
    return (value - reference) / reference * 100.0 if reference else math.nan


def _mean_gap(runs: Sequence[RunSummary], refs: dict[str, ReferenceSummary], field: str) -> float:
    gaps = [
        gap_percent(getattr(r, field), refs[r.instance].reference_energy_j)
        for r in runs
        if r.instance in refs
    ]
    return float(np.mean(gaps)) if gaps else math.nan


def _fmt(value: float, digits: int = 2) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "—"


# ---------------------------------------------------------------------------------------------- tables 2-3


@dataclass(frozen=True)
class ComparisonRow:
    """One learning rate of Table 2 or 3: baseline against G-F, both against the references."""

    learning_rate_nop: float
    seeds: int
    baseline_average: MeanStd
    method_average: MeanStd
    average_conserving_percent: float
    baseline_best: MeanStd
    method_best: MeanStd
    best_conserving_percent: float
    reference: MeanStd
    central: MeanStd
    baseline_average_gap_percent: float
    method_average_gap_percent: float
    baseline_best_gap_percent: float
    method_best_gap_percent: float


def comparison_rows(
    protocol: TableProtocol, runs: Sequence[RunSummary], refs: Sequence[ReferenceSummary]
) -> list[ComparisonRow]:
    """Aggregate run summaries into one row per learning rate of the protocol."""
    rows = []
    for lr in protocol.learning_rates:
        base = [r for r in runs if r.algo == protocol.baseline and math.isclose(r.learning_rate_nop, lr)]
        meth = [r for r in runs if r.algo == protocol.method and math.isclose(r.learning_rate_nop, lr)]
        instances = {r.instance for r in base} | {r.instance for r in meth}
        ref_by = {r.instance: r for r in refs if r.instance in instances}
        ba, ma = MeanStd.of(r.average_energy_j for r in base), MeanStd.of(r.average_energy_j for r in meth)
        bb, mb = MeanStd.of(r.best_energy_j for r in base), MeanStd.of(r.best_energy_j for r in meth)
        rows.append(
            ComparisonRow(
                learning_rate_nop=lr,
                seeds=len(instances),
                baseline_average=ba,
                method_average=ma,
                average_conserving_percent=energy_conserving_percent(ba.mean, ma.mean),
                baseline_best=bb,
                method_best=mb,
                best_conserving_percent=energy_conserving_percent(bb.mean, mb.mean),
                reference=MeanStd.of(r.reference_energy_j for r in ref_by.values()),
                central=MeanStd.of(r.central_energy_j for r in ref_by.values()),
                baseline_average_gap_percent=_mean_gap(base, ref_by, "average_energy_j"),
                method_average_gap_percent=_mean_gap(meth, ref_by, "average_energy_j"),
                baseline_best_gap_percent=_mean_gap(base, ref_by, "best_energy_j"),
                method_best_gap_percent=_mean_gap(meth, ref_by, "best_energy_j"),
            )
        )
    return rows


def comparison_markdown(protocol: TableProtocol, rows: Sequence[ComparisonRow], *, note: str = "") -> str:
    """The table as Markdown: the paper's columns, then the reference columns, then the definitions."""
    b, m = algorithm(protocol.baseline).label, algorithm(protocol.method).label
    head = [
        "LR_NOP",
        f"Avg {b}",
        f"Avg {m} (ours)",
        "Energy Conserving (%)",
        f"Best {b}",
        f"Best {m} (ours)",
        "Energy Conserving (%)",
        "PyVRP reference",
        "Central sinks, optimal order",
        f"Gap avg {b} (%)",
        f"Gap avg {m} (%)",
        f"Gap best {b} (%)",
        f"Gap best {m} (%)",
    ]
    lines = [
        f"### {protocol.title}",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|",
    ]
    u = ENERGY_UNIT
    for r in rows:
        cells = [
            f"{r.learning_rate_nop:g}",
            r.baseline_average.format(u),
            r.method_average.format(u),
            _fmt(r.average_conserving_percent),
            r.baseline_best.format(u),
            r.method_best.format(u),
            _fmt(r.best_conserving_percent),
            r.reference.format(u),
            r.central.format(u),
            _fmt(r.baseline_average_gap_percent),
            _fmt(r.method_average_gap_percent),
            _fmt(r.baseline_best_gap_percent),
            _fmt(r.method_best_gap_percent),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", DEFINITIONS]
    if rows and math.isfinite(rows[0].central.mean) and math.isfinite(rows[0].reference.mean):
        c, ref = rows[0].central.mean, rows[0].reference.mean
        lines += [
            "",
            (
                f"Sink choice vs order: through the central sinks the optimal order costs {c / u:.2f} "
                f"(mean); choosing the sinks too (the GTSP reference) saves another "
                f"{energy_conserving_percent(c, ref):.2f}% ({ref / u:.2f}). A central-sink baseline can "
                "gain at most its distance to the first figure by ordering better; only a method that "
                "chooses sinks can go below it."
            ),
        ]
    if note:
        lines += ["", note]
    return "\n".join(lines) + "\n"


COMPARISON_CSV_COLUMNS = (
    "learning_rate_nop",
    "seeds",
    "baseline_average_energy_j_mean",
    "baseline_average_energy_j_std",
    "method_average_energy_j_mean",
    "method_average_energy_j_std",
    "average_energy_conserving_percent",
    "baseline_best_energy_j_mean",
    "baseline_best_energy_j_std",
    "method_best_energy_j_mean",
    "method_best_energy_j_std",
    "best_energy_conserving_percent",
    "reference_energy_j_mean",
    "reference_energy_j_std",
    "central_optimal_order_energy_j_mean",
    "central_optimal_order_energy_j_std",
    "baseline_average_gap_percent",
    "method_average_gap_percent",
    "baseline_best_gap_percent",
    "method_best_gap_percent",
)


def _csv(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(
            [
                ""
                if isinstance(v, float) and math.isnan(v)
                else repr(float(v))
                if isinstance(v, float)
                else v
                for v in row
            ]
        )
    return buf.getvalue()


def comparison_csv(protocol: TableProtocol, rows: Sequence[ComparisonRow]) -> str:
    """One line per learning rate, energies in J at full precision (empty cell = not defined)."""

    def line(r: ComparisonRow) -> list[Any]:
        return [
            r.learning_rate_nop,
            r.seeds,
            r.baseline_average.mean,
            r.baseline_average.std,
            r.method_average.mean,
            r.method_average.std,
            r.average_conserving_percent,
            r.baseline_best.mean,
            r.baseline_best.std,
            r.method_best.mean,
            r.method_best.std,
            r.best_conserving_percent,
            r.reference.mean,
            r.reference.std,
            r.central.mean,
            r.central.std,
            r.baseline_average_gap_percent,
            r.method_average_gap_percent,
            r.baseline_best_gap_percent,
            r.method_best_gap_percent,
        ]

    return _csv(COMPARISON_CSV_COLUMNS, (line(r) for r in rows))


def runs_csv(runs: Sequence[RunSummary], refs: Sequence[ReferenceSummary]) -> str:
    """Every run on its own line, with its instance's references (for a reader's own statistics)."""
    ref_by = {r.instance: r for r in refs}
    header = [*RunSummary.__dataclass_fields__, "steps_per_s", "reference_energy_j", "central_energy_j"]
    nan = math.nan

    def line(r: RunSummary) -> list[Any]:
        ref = ref_by.get(r.instance)
        return [
            *asdict(r).values(),
            r.steps_per_s,
            ref.reference_energy_j if ref else nan,
            ref.central_energy_j if ref else nan,
        ]

    return _csv(header, (line(r) for r in sorted(runs, key=lambda r: (r.algo, -r.learning_rate_nop, r.seed))))


# ---------------------------------------------------------------------------------------------- scaling


@dataclass(frozen=True)
class ScalingRow:
    """One algorithm at one K: cost and quality over seeds."""

    num_clusters: int
    num_sensors: int
    area_km2: float
    algo: str
    seeds: int
    wall_s: MeanStd
    steps_per_s: MeanStd
    nop_epochs: MeanStd
    best_energy: MeanStd
    average_energy: MeanStd
    best_gap_percent: float
    average_gap_percent: float
    reference: MeanStd
    reference_wall_s: MeanStd


def scaling_rows(
    runs: Sequence[RunSummary],
    refs: Sequence[ReferenceSummary],
    algos: Sequence[str],
    areas_km2: dict[int, float],
    sensors: dict[int, int],
) -> list[ScalingRow]:
    """One row per (K, algorithm), K ascending; ``areas_km2`` / ``sensors`` describe each K's instances."""
    rows = []
    ref_by = {r.instance: r for r in refs}
    for k in sorted({r.num_clusters for r in runs}):
        for algo in algos:
            sel = [r for r in runs if r.num_clusters == k and r.algo == algo]
            if not sel:
                continue
            mine = {r.instance: ref_by[r.instance] for r in sel if r.instance in ref_by}
            rows.append(
                ScalingRow(
                    num_clusters=k,
                    num_sensors=sensors.get(k, 0),
                    area_km2=areas_km2.get(k, math.nan),
                    algo=algo,
                    seeds=len(sel),
                    wall_s=MeanStd.of(r.wall_s for r in sel),
                    steps_per_s=MeanStd.of(r.steps_per_s for r in sel),
                    nop_epochs=MeanStd.of(r.nop_epochs for r in sel),
                    best_energy=MeanStd.of(r.best_energy_j for r in sel),
                    average_energy=MeanStd.of(r.average_energy_j for r in sel),
                    best_gap_percent=_mean_gap(sel, mine, "best_energy_j"),
                    average_gap_percent=_mean_gap(sel, mine, "average_energy_j"),
                    reference=MeanStd.of(r.reference_energy_j for r in mine.values()),
                    reference_wall_s=MeanStd.of(r.reference_wall_s for r in mine.values()),
                )
            )
    return rows


def scaling_markdown(rows: Sequence[ScalingRow], *, note: str = "") -> str:
    head = [
        "K",
        "sensors",
        "area (km²)",
        "algorithm",
        "wall (s)",
        "steps/s",
        "NOP epochs",
        "best energy",
        "avg energy",
        "gap best (%)",
        "gap avg (%)",
        "PyVRP reference",
        "reference wall (s)",
    ]
    lines = [
        "### Scaling: cost and quality against the number of clusters",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join(["---:"] * 3 + ["---"] + ["---:"] * 9) + "|",
    ]
    u = ENERGY_UNIT
    for r in rows:
        lines.append(
            "| "
            + " | ".join(
                [
                    str(r.num_clusters),
                    str(r.num_sensors),
                    _fmt(r.area_km2, 1),
                    algorithm(r.algo).label,
                    r.wall_s.format(1, 1),
                    r.steps_per_s.format(1, 0),
                    r.nop_epochs.format(1, 0),
                    r.best_energy.format(u),
                    r.average_energy.format(u),
                    _fmt(r.best_gap_percent),
                    _fmt(r.average_gap_percent),
                    r.reference.format(u),
                    r.reference_wall_s.format(1, 1),
                ]
            )
            + " |"
        )
    lines += [
        "",
        "Wall: the whole solve call per run; steps/s: environment steps (both partners) per second of "
        "training; gap (%) to PyVRP's near-optimal GTSP tour of the same instance, mean over seeds. "
        "Energies in 10^5 J. " + DEFINITIONS.split(". ", 1)[1],
    ]
    if note:
        lines += ["", note]
    return "\n".join(lines) + "\n"


SCALING_CSV_COLUMNS = (
    "num_clusters",
    "num_sensors",
    "area_km2",
    "algo",
    "seeds",
    "wall_s_mean",
    "wall_s_std",
    "steps_per_s_mean",
    "steps_per_s_std",
    "nop_epochs_mean",
    "best_energy_j_mean",
    "best_energy_j_std",
    "average_energy_j_mean",
    "average_energy_j_std",
    "best_gap_percent",
    "average_gap_percent",
    "reference_energy_j_mean",
    "reference_wall_s_mean",
)


def scaling_csv(rows: Sequence[ScalingRow]) -> str:
    return _csv(
        SCALING_CSV_COLUMNS,
        (
            [
                r.num_clusters,
                r.num_sensors,
                r.area_km2,
                r.algo,
                r.seeds,
                r.wall_s.mean,
                r.wall_s.std,
                r.steps_per_s.mean,
                r.steps_per_s.std,
                r.nop_epochs.mean,
                r.best_energy.mean,
                r.best_energy.std,
                r.average_energy.mean,
                r.average_energy.std,
                r.best_gap_percent,
                r.average_gap_percent,
                r.reference.mean,
                r.reference_wall_s.mean,
            ]
            for r in rows
        ),
    )
