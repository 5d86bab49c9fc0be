"""What the CHP learned, for the scene (pure: no viser): each sink candidate coloured by its chooser's
Q-value for choosing it, scaled within its cluster, and the lines that say so.

The core reads the Q-values (``ClusterHeadProcessor.preferences``, in ``Snapshot.chp_preferences`` while a
page asks for them); this module turns them into colours on a sequential scale (viridis: dark purple for
the cluster's least preferred candidate, yellow for its most preferred), the legend's line and the View
tab's note. ``dashboard.tab_view.preference_view`` draws them in one browser tab.
"""

from __future__ import annotations

import numpy as np

from core.algorithms import ALGORITHMS
from core.model.scenario import Scenario
from dashboard.legend import LegendEntry

SCALE = np.array(
    [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ],
    dtype=float,
)
"""Viridis at nine even stops, low to high: sequential, even in lightness, legible to colour-blind eyes."""

LEGEND_ENTRY = LegendEntry(
    "●",
    tuple(tuple(int(v) for v in SCALE[i]) for i in (0, 2, 4, 6, 8)),
    "CHP's preference in its cluster, low → high (its Q-value)",
)
"""The legend's line while the tab colours the candidates (``dashboard.tab_view.legend_view``)."""


def scale_colors(t: np.ndarray) -> np.ndarray:
    """(M,) values in [0, 1] -> (M, 3) uint8 colours on ``SCALE`` (linear between its stops)."""
    x = np.clip(np.asarray(t, dtype=float), 0.0, 1.0) * (len(SCALE) - 1)
    lo = np.minimum(np.floor(x).astype(np.int64), len(SCALE) - 2)
    f = (x - lo)[:, None]
    return np.round(SCALE[lo] * (1.0 - f) + SCALE[lo + 1] * f).astype(np.uint8)


def within_clusters(scores: np.ndarray, cluster: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The candidates (the finite ``scores``) and their scores scaled to [0, 1] within their cluster:
    (M,) node indices and (M,) values, 0 for the cluster's lowest and 1 for its highest (1 for a cluster
    whose candidates score alike, or that has one)."""
    scores = np.asarray(scores, dtype=float)
    nodes = np.flatnonzero(np.isfinite(scores))
    values, groups = scores[nodes], np.asarray(cluster)[nodes]
    k = int(groups.max()) + 1 if len(groups) else 0
    low, high = np.full(k, np.inf), np.full(k, -np.inf)
    np.minimum.at(low, groups, values)
    np.maximum.at(high, groups, values)
    span = high[groups] - low[groups]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(span > 0, (values - low[groups]) / np.where(span > 0, span, 1.0), 1.0)
    return nodes, t


def preference_colors(scenario: Scenario, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M,) the sink candidates' node indices and (M, 3) uint8 their colours: each chooser's Q-values of
    its candidates, scaled within the cluster (``within_clusters``), on ``SCALE``."""
    nodes, t = within_clusters(scores, scenario.cluster)
    return nodes, scale_colors(t)


def has_q_values(algo: str) -> bool:
    """Whether the algorithm's CHP is a Q-learner that plays (the baselines keep the central nodes)."""
    spec = ALGORITHMS.get(algo)
    return spec is not None and spec.plays_chp


def preference_note(algo: str, shown: bool) -> str:
    """The View tab's line under the toggle (``shown``: how many candidates are coloured now)."""
    spec = ALGORITHMS.get(algo)
    label = spec.label if spec is not None else algo
    if not has_q_values(algo):
        return f"{label} has no CHP Q-values: its sinks stay the central nodes, nothing learns them."
    kind = "Dueling" if spec.dueling else "DQN"
    beside = ", beside the attention NOP" if spec.nop == "attention" else ""
    who = f"{label}'s CHP ({kind} Q-network{beside})"
    if not shown:
        return f"{who}: waiting for its Q-values…"
    return f"{who}: each candidate's Q-value now, dark (least preferred) to yellow (most) in its cluster."


__all__ = [
    "LEGEND_ENTRY",
    "SCALE",
    "has_q_values",
    "preference_colors",
    "preference_note",
    "scale_colors",
    "within_clusters",
]
