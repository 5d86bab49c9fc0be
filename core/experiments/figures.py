"""Figs 5-6 (energy against NOP epoch, G-F against its baseline, one panel per learning rate) and the
scaling chart, as self-contained plotly HTML.

Curves are built from the training histories: x = NOP epoch, y = E_total of the best route so far and of
the epoch's (exploring) training route; the line is the mean over seeds and the band mean +- std. Runs that
stopped early (a Nash equilibrium) keep their last values to the longest run's end. Long runs are binned
to at most ``MAX_POINTS`` points: the epoch route is averaged within a bin, the best so far is its value at
the bin's end.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from core.algorithms import algorithm
from core.atomic import write_text_atomic
from core.experiments.protocol import TableProtocol
from core.experiments.tables import ENERGY_UNIT, ReferenceSummary, ScalingRow, nop_energies

MAX_POINTS = 1000
GAME_COLOUR, BASELINE_COLOUR = "#1f77b4", "#d62728"
"""The game framework's curves in blue, the central-sink baselines' in red."""


def curve_colour(algo: str) -> str:
    return GAME_COLOUR if algorithm(algo).plays_chp else BASELINE_COLOUR


@dataclass(frozen=True)
class EpochCurve:
    """Energy (J) against NOP epoch over seeds; all arrays (P,), P <= ``MAX_POINTS``."""

    epoch: np.ndarray
    """NOP epoch (1-based) at the end of each bin."""
    best_mean: np.ndarray
    best_std: np.ndarray
    route_mean: np.ndarray
    route_std: np.ndarray
    seeds: int


def forward_fill(series: Sequence[np.ndarray]) -> np.ndarray:
    """(S, n_max): each run's values, its last value repeated to the longest run's length."""
    n = max(len(s) for s in series)
    out = np.empty((len(series), n))
    for i, s in enumerate(series):
        out[i, : len(s)] = s
        out[i, len(s) :] = s[-1] if len(s) else np.nan
    return out


def bin_edges(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """(P + 1,) edges of P <= max_points consecutive, nearly equal bins covering 0..n."""
    p = min(n, max_points)
    return np.unique(np.linspace(0, n, p + 1).round().astype(np.int64))


def epoch_curve(results: Sequence[dict[str, Any]], max_points: int = MAX_POINTS) -> EpochCurve | None:
    """The mean/std curves of the training runs ``results`` (one per seed); None without data."""
    best = [nop_energies(r, "best_tour_length") for r in results]
    route = [nop_energies(r, "tour_length") for r in results]
    keep = [i for i, b in enumerate(best) if len(b)]
    if not keep:
        return None
    best_m = forward_fill([best[i] for i in keep])
    route_m = forward_fill([route[i] for i in keep])
    edges = bin_edges(best_m.shape[1], max_points)
    lo, hi = edges[:-1], edges[1:]
    best_b = best_m[:, hi - 1]
    route_b = np.add.reduceat(route_m, lo, axis=1) / (hi - lo)
    ddof = 1 if len(keep) > 1 else 0
    return EpochCurve(
        epoch=hi.astype(float),
        best_mean=best_b.mean(axis=0),
        best_std=best_b.std(axis=0, ddof=ddof),
        route_mean=route_b.mean(axis=0),
        route_std=route_b.std(axis=0, ddof=ddof),
        seeds=len(keep),
    )


def _band(
    fig: go.Figure,
    x: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
    colour: str,
    opacity: float,
    group: str,
    col: int,
) -> None:
    upper, lower = (mean + std) / ENERGY_UNIT, (mean - std) / ENERGY_UNIT
    fig.add_trace(
        go.Scatter(
            x=np.concatenate([x, x[::-1]]),
            y=np.concatenate([upper, lower[::-1]]),
            fill="toself",
            fillcolor=colour,
            opacity=opacity,
            line={"width": 0},
            hoverinfo="skip",
            showlegend=False,
            legendgroup=group,
        ),
        row=1,
        col=col,
    )


def comparison_figure(
    protocol: TableProtocol, results: Sequence[dict[str, Any]], refs: Sequence[ReferenceSummary]
) -> go.Figure:
    """Fig. 6 for one table: a panel per learning rate, G-F against the baseline, references as lines."""
    lrs = protocol.learning_rates
    titles = [f"({chr(ord('a') + i)}) LR_NOP = {lr:g}" for i, lr in enumerate(lrs)]
    fig = make_subplots(rows=1, cols=len(lrs), subplot_titles=titles, shared_yaxes=True)
    instances = {r["instance"] for r in results if r.get("kind") != "reference"}
    mine = [r for r in refs if r.instance in instances]
    ref_mean = float(np.mean([r.reference_energy_j for r in mine])) if mine else math.nan
    central_mean = float(np.mean([r.central_energy_j for r in mine])) if mine else math.nan
    for col, lr in enumerate(lrs, start=1):
        for algo in (protocol.baseline, protocol.method):
            runs = [
                r
                for r in results
                if r.get("kind") != "reference"
                and r["algo"] == algo
                and math.isclose(float(r["learning_rate_nop"]), lr)
            ]
            curve = epoch_curve(runs)
            if curve is None:
                continue
            colour, label, first = curve_colour(algo), algorithm(algo).label, col == 1
            x = curve.epoch
            if curve.seeds > 1:
                _band(fig, x, curve.route_mean, curve.route_std, colour, 0.08, label, col)
                _band(fig, x, curve.best_mean, curve.best_std, colour, 0.2, label, col)
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=curve.route_mean / ENERGY_UNIT,
                    mode="lines",
                    name=f"{label}: epoch route",
                    line={"color": colour, "width": 1, "dash": "dot"},
                    legendgroup=label,
                    showlegend=first,
                ),
                row=1,
                col=col,
            )
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=curve.best_mean / ENERGY_UNIT,
                    mode="lines",
                    name=f"{label}: best so far",
                    line={"color": colour, "width": 2.5},
                    legendgroup=label,
                    showlegend=first,
                ),
                row=1,
                col=col,
            )
        for value, name, dash in (
            (central_mean, "central sinks, optimal order (PyVRP)", "dot"),
            (ref_mean, "PyVRP reference", "dash"),
        ):
            if math.isfinite(value):
                fig.add_trace(
                    go.Scatter(
                        x=[1, _max_epoch(results)],
                        y=[value / ENERGY_UNIT] * 2,
                        mode="lines",
                        name=name,
                        line={"color": "#444", "width": 1.5, "dash": dash},
                        legendgroup=name,
                        showlegend=col == 1,
                    ),
                    row=1,
                    col=col,
                )
        fig.update_xaxes(title_text="NOP epoch", row=1, col=col)
    fig.update_yaxes(title_text="energy (10^5 J)", row=1, col=1)
    n = len(instances)
    fig.update_layout(
        title=f"{protocol.title}: energy against NOP epoch, mean ± std over {n} seed(s)",
        template="plotly_white",
        height=480,
        width=420 * len(lrs) + 200,
    )
    return fig


def _max_epoch(results: Sequence[dict[str, Any]]) -> int:
    return max([int(r.get("nop_epochs", 1)) for r in results if r.get("kind") != "reference"] or [1])


def scaling_figure(rows: Sequence[ScalingRow]) -> go.Figure:
    """Cost growth with K: wall time per run (log scale) and the gap to the reference."""
    fig = make_subplots(
        rows=1, cols=2, subplot_titles=("wall time per run (s)", "gap of the best route to PyVRP (%)")
    )
    for algo in dict.fromkeys(r.algo for r in rows):
        sel = [r for r in rows if r.algo == algo]
        k = [r.num_clusters for r in sel]
        colour, label = curve_colour(algo), algorithm(algo).label
        fig.add_trace(
            go.Scatter(
                x=k,
                y=[r.wall_s.mean for r in sel],
                mode="lines+markers",
                name=label,
                error_y={"array": [0 if math.isnan(r.wall_s.std) else r.wall_s.std for r in sel]},
                line={"color": colour},
                legendgroup=label,
            ),
            row=1,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=k,
                y=[r.best_gap_percent for r in sel],
                mode="lines+markers",
                name=label,
                line={"color": colour},
                legendgroup=label,
                showlegend=False,
            ),
            row=1,
            col=2,
        )
    ref = {r.num_clusters: r.reference_wall_s.mean for r in rows}
    fig.add_trace(
        go.Scatter(
            x=list(ref),
            y=list(ref.values()),
            mode="lines+markers",
            name="PyVRP reference",
            line={"color": "#444", "dash": "dash"},
        ),
        row=1,
        col=1,
    )
    fig.update_yaxes(type="log", dtick=1, row=1, col=1)  # labels at powers of ten only
    ks = sorted({r.num_clusters for r in rows})
    fig.update_xaxes(
        title_text="clusters K (10 sensors each)", type="log", tickvals=ks, ticktext=[str(k) for k in ks]
    )
    fig.update_layout(
        title="Scaling: cost and quality against the number of clusters",
        template="plotly_white",
        height=460,
        width=1100,
    )
    return fig


def write_figure(fig: go.Figure, path: str | Path) -> None:
    """A self-contained HTML file (plotly.js inlined: opens offline), written atomically."""
    write_text_atomic(path, fig.to_html(include_plotlyjs=True, full_html=True))
