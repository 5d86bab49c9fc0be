"""What the Runs tab's "Compare runs" shows of 2-4 recorded runs (``core.runs.compare``), as pure figures
and text (no viser).

``energy_overlay_figure`` draws each run's best energy per epoch (over its sorties, as the run's own energy
chart drew its "best so far" line) in one chart, one trace per run named by the run; ``routes_figure``
draws each run's best route (sinks and route in x/y) in small maps with tied axes, in the run's colour;
``differences_markdown`` is the table of the settings that differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.runs.compare import ComparedRun, Difference
from dashboard.charts import MAX_POINTS, FigureJson, _finite_list, decimate_indices
from dashboard.figures import (
    BASE_COLOR,
    CENTRAL_COLOR,
    SENSOR_COLOR,
    SINK_COLOR,
    RoutePair,
    _plotly_values,
    _route_xy,
    _scale,
)
from dashboard.scene import layout_positions
from dashboard.texts import format_energy

RUN_COLORS = ("#1f5ad2", "#e8710a", "#2ca02c", "#c0307a")
"""One colour per compared run, in the order chosen: its energy curve and its route."""
MAP_COLUMNS = 2
"""Maps per row in ``routes_figure`` (2 runs: one row; 3 or 4: two)."""
MAP_GAP = 0.08
"""The gap between two maps of a row, as a share of the figure's width."""
TITLE_PX, TICKS_PX = 30.0, 22.0
"""A map's title (the run's name and energy, two lines) above it; an upper row's x tick labels."""
MAP_MARGIN_PX = {"l": 44, "r": 8, "t": 4 + TITLE_PX, "b": 40}
FIGURE_WIDTH_PX = 400.0
"""About the width of a figure in the control panel."""


def run_color(i: int) -> str:
    return RUN_COLORS[i % len(RUN_COLORS)]


def energy_overlay_figure(runs: list[ComparedRun] | None, max_points: int = MAX_POINTS) -> FigureJson:
    """The runs' best energy so far (kJ) per epoch, one line each, named by the run (None: a placeholder)."""
    data: list[dict[str, Any]] = []
    for i, run in enumerate(runs or []):
        idx = decimate_indices(len(run.epochs), max_points)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "name": run.name,
                "x": run.epochs[idx].tolist(),
                "y": _finite_list(run.best_energy_j[idx] / 1000.0),
                "line": {"color": run_color(i), "width": 2},
                "hovertemplate": "epoch %{x}: %{y:,.1f} kJ<extra>" + run.name + "</extra>",
            }
        )
    layout: dict[str, Any] = {
        "title": {"text": "Best energy per epoch (kJ, over its sorties)", "font": {"size": 13}, "x": 0.02},
        "margin": {"l": 56, "r": 16, "t": 34, "b": 40 + 18 * max(1, len(data))},
        "xaxis": {"title": {"text": "epoch", "standoff": 4}, "zeroline": False},
        "yaxis": {"title": {"text": "kJ"}, "zeroline": False},
        "legend": {
            "orientation": "h",
            "yref": "container",
            "y": 0.0,
            "yanchor": "bottom",
            "font": {"size": 10},
        },
        "plot_bgcolor": "#ffffff",
        "paper_bgcolor": "#ffffff",
        "font": {"size": 11},
    }
    if not data:
        layout["xaxis"]["range"], layout["yaxis"]["range"] = [0, 1], [0, 1]
    return FigureJson({"data": data, "layout": layout})


def energy_overlay_aspect(runs: list[ComparedRun] | None) -> float:
    """Height over width of the overlay: taller by one legend row per run."""
    return 0.62 + 0.04 * len(runs or [])


@dataclass(frozen=True)
class MapGrid:
    """Where ``routes_figure`` puts its maps, in pixels of a figure ``width_px`` wide."""

    rows: int
    columns: int
    map_w: float
    map_h: float
    width_px: float

    @property
    def plot_h(self) -> float:
        """The maps and the room between two rows (the upper row's x ticks, the lower row's title)."""
        return self.rows * self.map_h + (self.rows - 1) * (TICKS_PX + TITLE_PX)

    @property
    def height_px(self) -> float:
        return self.plot_h + MAP_MARGIN_PX["t"] + MAP_MARGIN_PX["b"]


def map_grid(runs: list[ComparedRun] | None, width_px: float = FIGURE_WIDTH_PX) -> MapGrid:
    """The maps' grid for ``runs``: ``MAP_COLUMNS`` a row, each as deep as the deepest area drawn at one
    scale (at most 1.2 x its width)."""
    n = max(1, len(runs or []))
    columns = min(MAP_COLUMNS, n)
    rows = math.ceil(n / columns)
    spans = [np.ptp(layout_positions(r.scenario), axis=0) for r in runs or [] if r.scenario is not None]
    depth_over_width = max((float(s[1] / s[0]) for s in spans if s[0] > 0), default=0.5)
    inner = width_px - MAP_MARGIN_PX["l"] - MAP_MARGIN_PX["r"]
    map_w = inner * (1.0 - MAP_GAP * (columns - 1)) / columns
    return MapGrid(rows, columns, map_w, min(map_w * depth_over_width, 1.2 * map_w), width_px)


def routes_aspect(runs: list[ComparedRun] | None, width_px: float = FIGURE_WIDTH_PX) -> float:
    """Height over width of ``routes_figure`` so that its maps, at one scale, fill a ``width_px`` figure."""
    return float(np.clip(map_grid(runs, width_px).height_px / width_px, 0.3, 1.6))


def routes_figure(runs: list[ComparedRun] | None) -> FigureJson:
    """Each run's best route in a small map (``MAP_COLUMNS`` a row), all axes tied: sensors, sinks (red:
    moved off the central node), base station and the route in the run's colour, the run's name and its
    best energy above the map (None: a placeholder)."""
    runs = runs or []
    grid = map_grid(runs)
    rows, columns = grid.rows, grid.columns
    width = (1.0 - MAP_GAP * (columns - 1)) / columns
    height = grid.map_h / grid.plot_h
    row_step = (grid.map_h + TICKS_PX + TITLE_PX) / grid.plot_h
    layout: dict[str, Any] = {
        "margin": MAP_MARGIN_PX,
        "showlegend": False,
        "annotations": [],
        "plot_bgcolor": "#ffffff",
        "paper_bgcolor": "#ffffff",
        "font": {"size": 11},
    }
    data: list[dict[str, Any]] = []
    if not runs:
        layout["xaxis"] = {"visible": False}
        layout["yaxis"] = {"visible": False}
        layout["annotations"] = [{"text": "no runs compared", "showarrow": False, "x": 0.5, "y": 0.5}]
        return FigureJson({"data": data, "layout": layout})
    unit = "units"
    for i, run in enumerate(runs):
        row, col = divmod(i, columns)
        suffix = "" if i == 0 else str(i + 1)
        xa, ya = f"x{suffix}", f"y{suffix}"
        top = 1.0 - row * row_step
        left = col * (width + MAP_GAP)
        xaxis: dict[str, Any] = {
            "domain": [left, left + width],
            "anchor": ya,
            "showticklabels": row == rows - 1 or i + columns >= len(runs),
        }
        yaxis: dict[str, Any] = {"domain": [top - height, top], "anchor": xa, "showticklabels": col == 0}
        if i == 0:
            yaxis["scaleanchor"] = "x"
        else:
            xaxis["matches"], yaxis["matches"] = "x", "y"
        layout[f"xaxis{suffix}"], layout[f"yaxis{suffix}"] = xaxis, yaxis
        title = f"<b>{run.name}</b><br>{format_energy(run.best_route_energy_j)}"
        if run.scenario is None or run.heads is None or run.order is None:
            title += "<br>(no coordinates: an explicit-distance instance)"
        layout["annotations"].append(
            {
                "text": title,
                "xref": f"{xa} domain",
                "yref": f"{ya} domain",
                "x": 0.5,
                "y": 1.0,
                "yanchor": "bottom",
                "showarrow": False,
                "font": {"size": 10, "color": run_color(i)},
            }
        )
        if run.scenario is None or run.heads is None or run.order is None:
            continue
        data.extend(_map_traces(run, run_color(i), xa, ya))
        unit = _scale(run.scenario)[1]
    for name in [key for key in layout if key.startswith("xaxis")]:
        if layout[name]["showticklabels"]:
            layout[name]["title"] = {"text": f"x ({unit})", "standoff": 2}
    layout["yaxis"]["title"] = {"text": f"y ({unit})"}
    return FigureJson({"data": data, "layout": layout})


def _map_traces(run: ComparedRun, color: str, xa: str, ya: str) -> list[dict[str, Any]]:
    s = run.scenario
    div, _ = _scale(s)
    pos = layout_positions(s) / div
    uavs = int(run.settings.get("game.uavs") or 1)
    objective = str(run.settings.get("game.objective") or "energy")
    pair = RoutePair(
        s, run.order, run.heads, run.order, 0.0, 0.0, uav=run.uav, uavs=uavs, objective=objective
    )
    xy = _route_xy(s, run.heads, run.order, div, pair)
    moved = np.asarray(run.heads) != s.central_nodes
    traces: list[dict[str, Any]] = [
        {
            "type": "scatter",
            "mode": "markers",
            "x": pos[:, 0].tolist(),
            "y": pos[:, 1].tolist(),
            "marker": {"size": 3, "color": SENSOR_COLOR},
            "name": "sensor",
            "hoverinfo": "skip",
        },
        {
            "type": "scatter",
            "mode": "lines",
            "x": _plotly_values(xy[:, 0]),
            "y": _plotly_values(xy[:, 1]),
            "line": {"color": color, "width": 2},
            "name": f"{run.name} route",
        },
        {
            "type": "scatter",
            "mode": "markers",
            "x": pos[run.heads, 0].tolist(),
            "y": pos[run.heads, 1].tolist(),
            "marker": {
                "size": 7,
                "symbol": "diamond",
                "color": [SINK_COLOR if m else CENTRAL_COLOR for m in moved],
            },
            "name": f"{run.name} sinks",
            "text": [f"C{int(s.cluster_ids[c])}" for c in range(s.num_clusters)],
        },
    ]
    if s.has_base:
        b = np.asarray(s.base_station) / div
        traces.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": [float(b[0])],
                "y": [float(b[1])],
                "marker": {"size": 9, "symbol": "square", "color": BASE_COLOR},
                "name": "base station",
            }
        )
    for trace in traces:
        trace["xaxis"], trace["yaxis"] = xa, ya
    return traces


def format_setting(value: Any) -> str:
    """A setting's value as the table shows it: on/off, numbers as typed (``%g``-like), None as "–"."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def differences_markdown(runs: list[ComparedRun], differences: list[Difference]) -> str:
    """The table of the settings that differ between ``runs`` (a column per run, in its colour), or a line
    saying that every setting is the same."""
    if not differences:
        return f"**Settings:** all the same in the {len(runs)} runs."
    head = " | ".join(f'<span style="color:{run_color(i)}">■</span> {run.name}' for i, run in enumerate(runs))
    rows = [
        f"| `{d.setting}` | " + " | ".join(format_setting(v) for v in d.values) + " |" for d in differences
    ]
    same = "setting differs" if len(differences) == 1 else "settings differ"
    lines = [
        f"**{len(differences)} {same}** (the others are the same in every run):",
        "",
        f"| Setting | {head} |",
        "|:--|" + "--:|" * len(runs),
        *rows,
    ]
    if any(d.setting == "scenario.layout" for d in differences):
        lines += [
            "",
            "`scenario.layout`: a fingerprint of the sensors' positions, the base and the launch sites.",
        ]
    return "\n".join(lines)
