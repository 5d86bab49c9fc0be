"""A game's replay as one self-contained HTML file: a plotly figure with one frame per sampled epoch.

Each frame draws, at the end of its epoch, the game's best route (from the base and back, as one tour) and
its sinks over the sensors coloured by cluster, with the central-node route (the best tour through every
cluster's central node) for comparison; the frame's title gives the epoch, its round and partner and the
best route's energy. A slider, Play and Pause buttons and the arrow keys move through the frames.
plotly.js is embedded inline, so the file opens with no server and no network.

A long game is sampled: at most ``MAX_FRAMES`` frames, evenly spaced, the first and the last epoch always
included (the caption says so), which bounds the file (about 4 MB of plotly.js plus some 3 KB a frame at
K = 20).

``ReplayGame`` is what the figure is built from: ``game_from_timeline`` takes a running game's timeline
(``core.game.timeline``, the dashboard's Replay), ``game_from_run`` a recorded run folder (its
routes.jsonl, history.jsonl and config.json, ``core.runs.recorder``).
"""

from __future__ import annotations

import bisect
import html
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.atomic import write_text_atomic
from core.game.timeline import PARTNERS, Route, Timeline
from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.routing.objective import RouteObjective

MAX_FRAMES = 200
"""Most frames in a replay file; a longer game is sampled evenly (first and last epoch kept)."""
DIV_ID = "replay"
"""The figure's element id in the page."""
CLUSTER_COLOURS = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
    "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d",
    "#9edae5", "#393b79", "#637939", "#8c6d31",
)  # fmt: skip
"""Sensors' colours by cluster (cycled beyond 20 clusters); red is kept for the sinks."""
ROUTE_COLOUR, SINK_COLOUR, CENTRAL_COLOUR, BASE_COLOUR = "#1f5ad2", "#e1143c", "#7d7d7d", "#222222"


@dataclass(frozen=True)
class ReplayGame:
    """What a replay draws: a game's best routes over its epochs, on one scenario."""

    scenario: Scenario
    routes: tuple[Route, ...]
    """The best routes in epoch order, each from its ``epoch`` on (at least one)."""
    last_epoch: int
    """The newest epoch the game played: the last frame."""
    energy_j: np.ndarray
    """(n,) the best route's UAV energy over its sorties at the end of epochs 1..n (nan: not known)."""
    rounds: np.ndarray
    """(n,) the game round of epochs 1..n."""
    partners: np.ndarray
    """(n,) who trained in epochs 1..n (0 the CHP, 1 the NOP)."""
    central: Route | None = None
    """The central-node route drawn for comparison (None: not drawn)."""
    uav: UavParams | None = None
    """With ``params``: prices the routes whose energy the history lacks (epoch 0) and the central route."""
    params: GameParams | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if not self.routes:
            raise ValueError("a replay needs at least one recorded route")

    def route_at(self, epoch: int) -> Route:
        """The best route at the end of ``epoch`` (the first route for an earlier epoch)."""
        i = bisect.bisect_right([r.epoch for r in self.routes], epoch) - 1
        return self.routes[max(i, 0)]

    def energy_at(self, epoch: int) -> float:
        """The best route's energy at the end of ``epoch`` (J; nan when neither recorded nor priceable)."""
        if 1 <= epoch <= len(self.energy_j) and math.isfinite(self.energy_j[epoch - 1]):
            return float(self.energy_j[epoch - 1])
        return self.price(self.route_at(epoch))

    def price(self, route: Route) -> float:
        """``route``'s UAV energy over its sorties under ``uav`` and ``params`` (nan without them)."""
        if self.uav is None or self.params is None:
            return float("nan")
        objective = RouteObjective(self.scenario, self.uav, self.params)
        return float(objective.uav_energy(route.heads, route.order, route.tour_length))


def game_from_timeline(
    timeline: Timeline,
    scenario: Scenario,
    *,
    uav: UavParams | None = None,
    params: GameParams | None = None,
    central: Route | None = None,
    name: str = "",
) -> ReplayGame:
    """The replay of a running (or finished) game from its timeline; ValueError before its first route."""
    history = timeline.history
    n = 0 if history is None else history.n

    def column(key: str) -> np.ndarray:
        return np.array(history.column(key)[:n], dtype=float) if n else np.zeros(0)

    return ReplayGame(
        scenario=scenario,
        routes=tuple(timeline.best_routes()),
        last_epoch=timeline.last_epoch,
        energy_j=column("best_energy_j"),
        rounds=column("round"),
        partners=column("partner"),
        central=central,
        uav=uav,
        params=params,
        name=name or scenario.name,
    )


def central_route(scenario: Scenario, params: GameParams | None = None, time_limit_s: float = 2.0) -> Route:
    """The best tour PyVRP finds in ``time_limit_s`` through every cluster's central node (under a radio
    range, its sink candidate nearest the centroid), finished by the descent."""
    from core.model.radio import sink_candidates
    from core.routing.objective import central_candidates
    from core.routing.reference import solve_reference

    heads = scenario.central_nodes.copy()
    if params is not None and params.radio_range_m is not None:
        candidates = sink_candidates(scenario, params.radio_range_m)
        if candidates.uncovered:
            raise ValueError(candidates.message(scenario))
        heads = central_candidates(scenario, candidates.mask)
    result = solve_reference(scenario, heads_allowed=heads, time_limit_s=time_limit_s)
    order = np.asarray(result.order, dtype=np.int32)
    return Route(0, np.asarray(heads, dtype=np.int32), order, float(scenario.tour_length(heads, order)))


def game_from_run(run_dir: str | Path, central_time_limit_s: float | None = 2.0) -> ReplayGame:
    """The replay of a recorded run folder; ``central_time_limit_s`` None draws no central-node route.

    Raises ``RunError`` (a ValueError) naming the problem: not a run folder, no scenario document (an
    explicit-distance instance), no routes.jsonl (recorded before routes were kept) or no route in it yet.
    """
    from core.runs.recorder import RunError
    from core.runs.resume import read_config, read_history, read_routes

    path = Path(run_dir)
    config = read_config(path)
    if not config.get("scenario"):
        raise RunError(f"{path}: the run holds no scenario document (an explicit-distance instance)")
    routes = read_routes(path)
    if not routes:
        raise RunError(f"{path}: no route recorded yet (routes.jsonl is empty)")
    try:
        scenario = Scenario.from_dict(config["scenario"], source=str(path / "config.json"))
        uav = UavParams(**config["uav"])
        params = GameParams(**config["game"])
    except (KeyError, TypeError) as e:
        raise RunError(f"{path / 'config.json'}: incomplete run config ({e})") from None
    history = read_history(path)
    last = max(len(history["epoch"]), routes[-1].epoch)
    central = None if central_time_limit_s is None else central_route(scenario, params, central_time_limit_s)
    return ReplayGame(
        scenario=scenario,
        routes=tuple(routes),
        last_epoch=last,
        energy_j=history["best_energy_j"],
        rounds=history["round"],
        partners=history["partner"],
        central=central,
        uav=uav,
        params=params,
        name=str(config.get("name") or path.name),
    )


def sample_epochs(first: int, last: int, max_frames: int = MAX_FRAMES) -> list[int]:
    """At most ``max_frames`` epochs from ``first`` to ``last``, evenly spaced, both ends included."""
    if max_frames < 2:
        raise ValueError(f"max_frames must be an integer >= 2, got {max_frames!r}")
    if last <= first:
        return [first]
    if last - first + 1 <= max_frames:
        return list(range(first, last + 1))
    return sorted({int(round(v)) for v in np.linspace(first, last, max_frames)})


def _scale(scenario: Scenario) -> tuple[float, str]:
    return (1000.0, "km") if scenario.distance == "euclidean" else (1.0, "units")


def _coords(values: np.ndarray) -> list[float | None]:
    return [None if not math.isfinite(v) else round(float(v), 5) for v in values]


def route_points(scenario: Scenario, route: Route) -> tuple[np.ndarray, list[int]]:
    """(P, 2) the route's polyline (the base, the sinks in visiting order, the base; without a base the
    closed cycle) in the scenario's units, and each point's node index (-1: the base)."""
    nodes = [int(route.heads[k]) for k in route.order]
    pts = scenario.positions[nodes]
    if scenario.has_base:
        base = np.asarray(scenario.base_station, dtype=float)[None, :]
        return np.vstack([base, pts, base]), [-1, *nodes, -1]
    return np.vstack([pts, pts[:1]]), [*nodes, nodes[0]]


def _energy_text(energy_j: float) -> str:
    if not math.isfinite(energy_j):
        return "energy not known"
    return f"{energy_j / 1000.0:,.1f} kJ" if energy_j >= 10_000 else f"{energy_j:,.0f} J"


def _frame_title(game: ReplayGame, epoch: int) -> str:
    route = game.route_at(epoch)
    text = f"Epoch {epoch} of {game.last_epoch}"
    if 1 <= epoch <= len(game.rounds) and math.isfinite(game.rounds[epoch - 1]):
        text += (
            f" · round {int(game.rounds[epoch - 1]) + 1}, {PARTNERS[int(game.partners[epoch - 1])]} trained"
        )
    div, unit = _scale(game.scenario)
    return f"{text} · best route {route.tour_length / div:,.2f} {unit}, {_energy_text(game.energy_at(epoch))}"


def replay_figure(game: ReplayGame, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """The replay as a plotly figure (a plain dictionary): static traces, then the route and the sinks,
    which every frame (named by its epoch) replaces; the slider's steps and the Play / Pause buttons."""
    s = game.scenario
    div, unit = _scale(s)
    pos = s.positions / div
    colours = [CLUSTER_COLOURS[int(k) % len(CLUSTER_COLOURS)] for k in s.cluster]
    data: list[dict[str, Any]] = [
        {
            "type": "scatter",
            "mode": "markers",
            "name": "sensors (colour: cluster)",
            "x": _coords(pos[:, 0]),
            "y": _coords(pos[:, 1]),
            "marker": {"color": colours, "size": 6},
            "text": [f"sensor {n}, cluster {s.cluster_ids[k]}" for n, k in zip(s.node_ids, s.cluster)],
            "hoverinfo": "text",
        }
    ]
    if game.central is not None:
        central_xy, _ = route_points(s, game.central)
        energy = game.price(game.central)
        label = "central-node route" + ("" if not math.isfinite(energy) else f" ({_energy_text(energy)})")
        data.append(
            {
                "type": "scatter",
                "mode": "lines+markers",
                "name": label,
                "x": _coords(central_xy[:, 0] / div),
                "y": _coords(central_xy[:, 1] / div),
                "line": {"color": CENTRAL_COLOUR, "width": 1.5, "dash": "dash"},
                "marker": {"symbol": "circle-open", "color": CENTRAL_COLOUR, "size": 10},
                "hoverinfo": "skip",
            }
        )
    if s.has_base:
        b = np.asarray(s.base_station, dtype=float) / div
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "name": "base station",
                "x": [round(float(b[0]), 5)],
                "y": [round(float(b[1]), 5)],
                "marker": {"symbol": "square", "color": BASE_COLOUR, "size": 12},
            }
        )
    route_index, sinks_index = len(data), len(data) + 1
    epochs = sample_epochs(game.routes[0].epoch, game.last_epoch, max_frames)

    def moving(epoch: int) -> list[dict[str, Any]]:
        route = game.route_at(epoch)
        xy, nodes = route_points(s, route)
        sinks = s.positions[route.heads] / div
        return [
            {
                "type": "scatter",
                "mode": "lines",
                "name": "best route (one tour from the base)",
                "x": _coords(xy[:, 0] / div),
                "y": _coords(xy[:, 1] / div),
                "customdata": nodes,
                "line": {"color": ROUTE_COLOUR, "width": 2.5},
                "hoverinfo": "skip",
            },
            {
                "type": "scatter",
                "mode": "markers",
                "name": "sinks chosen",
                "x": _coords(sinks[:, 0]),
                "y": _coords(sinks[:, 1]),
                "customdata": [int(h) for h in route.heads],
                "text": [
                    f"sink of cluster {c}: sensor {s.node_ids[h]}" for c, h in zip(s.cluster_ids, route.heads)
                ],
                "hoverinfo": "text",
                "marker": {"symbol": "diamond", "color": SINK_COLOUR, "size": 10, "line": {"width": 1}},
            },
        ]

    frames = [
        {
            "name": str(e),
            "data": moving(e),
            "traces": [route_index, sinks_index],
            "layout": {"title": {"text": _frame_title(game, e)}},
        }
        for e in epochs
    ]
    data.extend(moving(epochs[0]))
    animate = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}}
    layout = {
        "title": {
            "text": _frame_title(game, epochs[0]),
            "x": 0.01,
            "xanchor": "left",
            "yref": "container",
            "y": 0.99,
            "yanchor": "top",
        },
        "xaxis": {"title": {"text": f"x ({unit})"}},
        "yaxis": {"title": {"text": f"y ({unit})"}, "scaleanchor": "x"},
        "plot_bgcolor": "#ffffff",
        "legend": {"orientation": "h", "x": 0.0, "y": 1.0, "yanchor": "bottom", "font": {"size": 11}},
        "margin": {"l": 60, "r": 20, "t": 70, "b": 150},
        "updatemenus": [
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": 0.0,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 85},
                "showactive": False,
                "buttons": [
                    {
                        "label": "▶ Play",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                "mode": "immediate",
                                "fromcurrent": True,
                                "frame": {"duration": 150, "redraw": True},
                                "transition": {"duration": 0},
                            },
                        ],
                    },
                    {"label": "❚❚ Pause", "method": "animate", "args": [[None], animate]},
                ],
            }
        ],
        "sliders": [
            {
                "active": 0,
                "x": 0.16,
                "len": 0.84,
                "y": 0.0,
                "yanchor": "top",
                "currentvalue": {"prefix": "Epoch ", "font": {"size": 13}},
                "pad": {"t": 55},
                "steps": [
                    {"label": str(e), "method": "animate", "args": [[str(e)], animate]} for e in epochs
                ],
            }
        ],
    }
    return {"data": data, "layout": layout, "frames": frames}


_KEYS_JS = """
(function () {
  var gd = document.getElementById(%(div)s);
  document.addEventListener("keydown", function (event) {
    if (event.key !== "ArrowLeft" && event.key !== "ArrowRight") return;
    var slider = gd._fullLayout.sliders[0], steps = slider.steps;
    var i = Math.max(0, Math.min(steps.length - 1, slider.active + (event.key === "ArrowRight" ? 1 : -1)));
    event.preventDefault();
    Plotly.animate(gd, [steps[i].label], {mode: "immediate", frame: {duration: 0, redraw: true},
                                          transition: {duration: 0}});
    Plotly.relayout(gd, {"sliders[0].active": i});
  });
})();
"""


def replay_html(game: ReplayGame, max_frames: int = MAX_FRAMES) -> str:
    """The whole page: a heading, the caption (what is drawn, how the epochs were sampled), the figure
    with plotly.js inline, and the arrow keys bound to the slider."""
    import plotly.io as pio

    figure = replay_figure(game, max_frames)
    frames = len(figure["frames"])
    first, last = game.routes[0].epoch, game.last_epoch
    played = last - first + 1
    sampled = (
        f"all {frames} epochs from {first} to {last}"
        if frames == played
        else f"{frames} of the {played} epochs from {first} to {last}, evenly spaced (first and last "
        f"included; at most {max_frames} frames keep the file small)"
    )
    div = pio.to_html(
        figure,
        include_plotlyjs=True,
        full_html=False,
        div_id=DIV_ID,
        auto_play=False,
        default_height="max(480px, calc(100vh - 56px))",
        config={"displaylogo": False},
    )
    name = html.escape(game.name or game.scenario.name)
    caption = (
        f"The game's best route at the end of each epoch: {sampled}. Sensors are coloured by cluster, the "
        "red diamonds are the sinks the game chose, the blue line is its route drawn as one tour from the "
        "base and back (a route longer than one battery is flown as several sorties), the dashed grey line "
        "the best tour through every cluster's central node. The title gives the epoch's round, the partner "
        "that trained and the best route's energy over its sorties. Drag the slider, press ▶ Play, or use "
        "the ← and → keys."
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>Replay: {name}</title>\n"
        "<style>body{font-family:sans-serif;margin:8px 16px} h1{font-size:18px;margin:4px 0}"
        " p.caption{color:#333;max-width:1200px}</style>\n"
        "</head>\n<body>\n"
        f"<h1>Replay of {name}: the game's best route, epoch by epoch (how to read it: below)</h1>\n{div}\n"
        f'<p class="caption">{html.escape(caption)}</p>\n'
        f"<script>{_KEYS_JS % {'div': json.dumps(DIV_ID)}}</script>\n</body>\n</html>\n"
    )


def write_replay_html(path: str | Path, game: ReplayGame, max_frames: int = MAX_FRAMES) -> Path:
    """Write ``replay_html`` to ``path`` atomically; an unwritable path raises OSError naming it."""
    p = Path(path)
    if p.is_dir():
        raise OSError(f"{p}: is a folder, not a file name")
    if not p.parent.exists():
        raise OSError(f"{p.parent}: no such folder")
    text = replay_html(game, max_frames)
    try:
        write_text_atomic(p, text)
    except OSError as e:
        raise OSError(f"{p}: cannot be written ({e.strerror or e})") from None
    return p
