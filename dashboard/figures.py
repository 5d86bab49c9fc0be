"""The limbic-vs-central figure (the paper's Fig. 1a/1b): two route maps side by side, and its export.

``side_by_side_figure`` is a plotly figure (a plain dictionary, as ``dashboard.charts`` builds them) with the
central-sink route beside the game's route (left and right); their axes are tied (``matches``), so
zooming or panning one view moves the other the same way; ``side_by_side_aspect`` is its height over its
width for an area. ``comparison_document`` draws the same two maps
with matplotlib, with a legend, axis labels, the energies in the titles and the per-cluster table under
them, as SVG or PDF bytes (for a paper or a slide). Nothing here imports viser.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from core.game.compare import Breakdown
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import split_route
from dashboard.charts import FigureJson
from dashboard.scene import layout_positions
from dashboard.texts import format_energy

SENSOR_COLOR = "#9aa5b1"
CENTRAL_COLOR = "#555555"
SINK_COLOR = "#e1143c"
CENTRAL_ROUTE_COLOR = "#7d7d7d"
GAME_ROUTE_COLOR = "#1f5ad2"
BASE_COLOR = "#222222"
SITE_COLOR = "#6b4f2a"


@dataclass(frozen=True)
class RoutePair:
    """The two routes of the figure (node indices of one scenario) and their energies (J)."""

    scenario: Scenario
    central_order: np.ndarray
    heads: np.ndarray
    order: np.ndarray
    central_energy_j: float
    game_energy_j: float
    uav: UavParams | None = None
    """With it, each route is drawn as its sorties (from the base or a launch site; ``split_route``)."""
    uavs: int = 1
    objective: str = "energy"
    central_heads: np.ndarray | None = None
    """The central side's sinks (under a radio range each cluster's candidate nearest its centroid,
    ``CentralBaseline.heads``); None: ``Scenario.central_nodes``."""

    @property
    def central(self) -> np.ndarray:
        """The sinks the central-sink route flies through."""
        return self.scenario.central_nodes if self.central_heads is None else self.central_heads


def _scale(scenario: Scenario) -> tuple[float, str]:
    """Coordinates are drawn in km for a metric scenario, in the instance's own units otherwise."""
    return (1000.0, "km") if scenario.distance == "euclidean" else (1.0, "units")


def _route_xy(
    scenario: Scenario, heads: np.ndarray, order: np.ndarray, div: float, pair: RoutePair | None = None
) -> np.ndarray:
    """(P, 2) the route's polyline: with a base, each sortie from its site and back (with ``pair.uav``;
    else the one tour from the base), sorties apart by a NaN row; without one, the closed cycle."""
    pos = layout_positions(scenario) / div
    heads, order = np.asarray(heads), np.asarray(order)
    if not scenario.has_base:
        pts = pos[heads[order]]
        return np.vstack([pts, pts[:1]])
    sites = np.asarray(scenario.sites, dtype=float) / div
    bounds = [(0, len(order), 0)]
    if pair is not None and pair.uav is not None:
        plan = split_route(scenario, heads, order, pair.uav, uavs=pair.uavs, objective=pair.objective)
        bounds = [(x.start, x.stop, x.site) for x in plan.sorties]
    parts = []
    for i, (a, b, site) in enumerate(bounds):
        if i:
            parts.append(np.full((1, 2), np.nan))
        parts.append(np.vstack([sites[site], pos[heads[order[a:b]]], sites[site]]))
    return np.vstack(parts)


def _plotly_values(values: np.ndarray) -> list:
    """A coordinate column for plotly: NaN (a gap between sorties) as null."""
    return [None if np.isnan(v) else float(v) for v in values]


LEGEND_PX = 46
"""The legend's rows, at the figure's foot."""
MARGIN_PX = {"l": 44, "r": 8, "t": 34, "b": 40 + LEGEND_PX}
"""The side-by-side figure's margins (the titles above; the x axis, its title and the legend below)."""
MAP_GAP = 0.06
"""The gap between the two maps, as a share of the figure's width."""


def side_by_side_aspect(scenario: Scenario | None, width_px: float = 480.0) -> float:
    """The figure's height over its width (viser's ``aspect``) so that two maps of the area, side by side
    at one scale, fill a ``width_px`` wide figure with their titles, axes and legend."""
    if scenario is None:
        return 0.45
    xy = layout_positions(scenario)
    span = np.ptp(xy, axis=0)
    depth_over_width = float(span[1] / span[0]) if span[0] > 0 else 1.0
    map_w = (width_px - MARGIN_PX["l"] - MARGIN_PX["r"]) * (1.0 - MAP_GAP) / 2.0
    height = min(map_w * depth_over_width, 1.2 * map_w) + MARGIN_PX["t"] + MARGIN_PX["b"]
    return float(np.clip(height / width_px, 0.3, 1.1))


def side_by_side_figure(pair: RoutePair | None) -> FigureJson:
    """Central-sink route (left) and the game's route (right), with tied axes; a placeholder without data."""
    half = (1.0 - MAP_GAP) / 2.0
    layout: dict = {
        "margin": MARGIN_PX,
        "showlegend": True,
        "legend": {
            "orientation": "h",
            "yref": "container",  # at the figure's foot, under the x axes' titles, whatever the maps' height
            "y": 0.0,
            "yanchor": "bottom",
            "font": {"size": 10},
        },
        # Two maps side by side, at one scale, axes tied.
        "xaxis": {"domain": [0.0, half], "anchor": "y", "title": {"text": "x"}},
        "yaxis": {"domain": [0.0, 1.0], "title": {"text": "y"}, "scaleanchor": "x"},
        "xaxis2": {"domain": [1.0 - half, 1.0], "anchor": "y2", "matches": "x", "title": {"text": "x"}},
        "yaxis2": {"domain": [0.0, 1.0], "anchor": "x2", "matches": "y", "showticklabels": False},
        "annotations": [],
        "plot_bgcolor": "#ffffff",
    }
    if pair is None:
        layout["annotations"] = [{"text": "waiting for both routes…", "showarrow": False, "x": 0.5, "y": 0.5}]
        return FigureJson({"data": [], "layout": layout})
    s = pair.scenario
    div, unit = _scale(s)
    pos = layout_positions(s) / div
    central = pair.central
    data = []
    for i, (axis, heads, order, color, label, energy) in enumerate(
        (
            ("", central, pair.central_order, CENTRAL_ROUTE_COLOR, "Central sinks", pair.central_energy_j),
            ("2", pair.heads, pair.order, GAME_ROUTE_COLOR, "Game's sinks", pair.game_energy_j),
        )
    ):
        xa, ya = f"x{axis}", f"y{axis}"
        first = i == 0
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": pos[:, 0].tolist(),
                "y": pos[:, 1].tolist(),
                "marker": {"size": 4, "color": SENSOR_COLOR},
                "name": "sensor",
                "legendgroup": "sensor",
                "showlegend": first,
                "xaxis": xa,
                "yaxis": ya,
                "hoverinfo": "skip",
            }
        )
        xy = _route_xy(s, heads, order, div, pair)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": _plotly_values(xy[:, 0]),
                "y": _plotly_values(xy[:, 1]),
                "line": {"color": color, "width": 2},
                "name": f"{label} route",
                "xaxis": xa,
                "yaxis": ya,
            }
        )
        moved = np.asarray(heads) != central
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": pos[heads, 0].tolist(),
                "y": pos[heads, 1].tolist(),
                "marker": {
                    "size": 9,
                    "symbol": "diamond",
                    "color": [SINK_COLOR if m else CENTRAL_COLOR for m in moved],
                },
                "name": "sink (red: moved off the central node)",
                "legendgroup": "sink",
                "showlegend": not first,
                "text": [f"C{int(s.cluster_ids[c])}" for c in range(s.num_clusters)],
                "xaxis": xa,
                "yaxis": ya,
            }
        )
        if s.has_base:
            b = np.asarray(s.base_station) / div
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": [float(b[0])],
                    "y": [float(b[1])],
                    "marker": {"size": 11, "symbol": "square", "color": BASE_COLOR},
                    "name": "base station",
                    "legendgroup": "base",
                    "showlegend": first,
                    "xaxis": xa,
                    "yaxis": ya,
                }
            )
        if s.num_sites > 1:
            sites = np.asarray(s.sites[1:]) / div
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": sites[:, 0].tolist(),
                    "y": sites[:, 1].tolist(),
                    "marker": {"size": 10, "symbol": "triangle-up", "color": SITE_COLOR},
                    "name": "launch site",
                    "legendgroup": "site",
                    "showlegend": first,
                    "text": [f"site {i}" for i in range(1, s.num_sites)],
                    "xaxis": xa,
                    "yaxis": ya,
                }
            )
        layout["annotations"].append(
            {
                "text": f"<b>{label}</b>: {format_energy(energy)}",
                "xref": f"x{axis} domain",
                "yref": f"y{axis} domain",
                "x": 0.5,
                "y": 1.0,
                "yanchor": "bottom",
                "showarrow": False,
            }
        )
    layout["xaxis"]["title"]["text"] = f"x ({unit})"
    layout["xaxis2"]["title"]["text"] = f"x ({unit})"
    layout["yaxis"]["title"]["text"] = f"y ({unit})"
    return FigureJson({"data": data, "layout": layout})


def comparison_document(
    pair: RoutePair, breakdown: Breakdown | None, fmt: str = "svg", rows: int = 20
) -> bytes:
    """The two route maps (one legend, axis labels, energies) above the per-cluster table, as SVG or PDF
    (PNG too, for a slide). Text stays text in the SVG."""
    if fmt not in ("svg", "pdf", "png"):
        raise ValueError(f"figure format must be 'svg', 'pdf' or 'png', got {fmt!r}")
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    s = pair.scenario
    div, unit = _scale(s)
    pos = layout_positions(s) / div
    pts = pos if not s.has_base else np.vstack([pos, np.asarray(s.sites) / div])
    span = np.ptp(pts, axis=0) + 1e-9
    central = pair.central
    table_rows = breakdown.sorted("energy_saved_j")[:rows] if breakdown is not None else []
    # Sizes in inches: two maps one above the other at the area's own aspect, a legend row, the table.
    width, map_w = 11.0, 9.6
    map_h = float(np.clip(map_w * span[1] / span[0], 1.6, 5.0)) + 0.5
    table_h = 0.24 * (len(table_rows) + 1) if table_rows else 0.0
    height = 0.7 + 2 * (map_h + 0.55) + 0.6 + table_h + 0.3
    fig = Figure(figsize=(width, height))
    left = 0.9 / width

    def box(top_in: float, h_in: float) -> tuple[float, float, float, float]:
        return (left, 1 - (top_in + h_in) / height, map_w / width, h_in / height)

    panels = (
        ("Central sinks", central, pair.central_order, CENTRAL_ROUTE_COLOR, pair.central_energy_j),
        ("Game's sinks", np.asarray(pair.heads), pair.order, GAME_ROUTE_COLOR, pair.game_energy_j),
    )
    axes = []
    for i, (label, heads, order, color, energy) in enumerate(panels):
        ax = fig.add_axes(box(0.7 + i * (map_h + 0.55), map_h), sharex=axes[0] if axes else None)
        axes.append(ax)
        heads = np.asarray(heads)
        ax.scatter(pos[:, 0], pos[:, 1], s=6, color=SENSOR_COLOR, label="sensor", zorder=1)
        xy = _route_xy(s, heads, order, div, pair)
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.6, label=f"{label} route", zorder=2)
        moved = heads != central
        ax.scatter(
            *pos[heads[~moved]].T,
            s=34,
            marker="D",
            color=CENTRAL_COLOR,
            label="sink at the central node",
            zorder=3,
        )
        ax.scatter(
            *pos[heads[moved]].T,
            s=34,
            marker="D",
            color=SINK_COLOR,
            label="sink moved off the central node",
            zorder=3,
        )
        if s.has_base:
            b = np.asarray(s.base_station) / div
            ax.scatter([b[0]], [b[1]], s=60, marker="s", color=BASE_COLOR, label="base station", zorder=4)
        if s.num_sites > 1:
            sites = np.asarray(s.sites[1:]) / div
            ax.scatter(
                sites[:, 0], sites[:, 1], s=60, marker="^", color=SITE_COLOR, label="launch site", zorder=4
            )
        ax.set_title(f"{label}: {format_energy(energy)}", fontsize=11, loc="left")
        ax.set_xlabel(f"x ({unit})")
        ax.set_ylabel(f"y ({unit})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, color="#e5e8ec", lw=0.6)
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    legend_top = 0.7 + 2 * (map_h + 0.55)
    fig.legend(
        handles,
        labels,
        loc="upper center",
        ncol=3,
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, 1 - legend_top / height),
    )
    saving = pair.central_energy_j - pair.game_energy_j
    fig.suptitle(
        f"{s.name}: the game's sinks save {format_energy(saving)} "
        f"({saving / pair.central_energy_j * 100:.1f} %) over the central sinks (same UAV, same height)",
        fontsize=12,
        y=1 - 0.25 / height,
    )
    if table_rows:
        tab = fig.add_axes(box(legend_top + 0.6, table_h))
        tab.axis("off")
        cells = [
            [
                f"C{r.cluster_id}",
                str(r.position),
                f"{r.central_node} → {r.sink_node}",
                f"{r.moved:,.0f}",
                f"{r.length_saved:,.0f}",
                f"{r.energy_saved_j / 1e3:,.2f}",
            ]
            for r in table_rows
        ]
        u = "m" if unit == "km" else "units"
        header = [
            "cluster",
            "visit",
            "central → sink (node)",
            f"moved ({u})",
            f"tour saved ({u})",
            "energy saved (kJ)",
        ]
        t = tab.table(
            cellText=cells, colLabels=header, loc="upper center", cellLoc="center", bbox=(0.0, 0.0, 1.0, 1.0)
        )
        t.auto_set_font_size(False)
        t.set_fontsize(8)
    out = io.BytesIO()
    # Text stays text (editable, searchable) in the SVG; TrueType fonts in the PDF.
    with matplotlib.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
        fig.savefig(out, format=fmt, dpi=120)
    return out.getvalue()
