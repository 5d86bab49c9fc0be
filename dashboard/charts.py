"""Plotly charts of a snapshot's history, built as plain figure dictionaries (no plotly validation cost).

``energy_figure`` draws E_total per epoch (training route, greedy route, best so far) under the snapshot's
current UAV parameters and flight height (the best route over its sorties, given its routes), with the
central-sink baseline as a dashed reference line;
``utility_figure`` draws the CHP's and the NOP's utility 1/E per epoch and the greedy probability epsilon.
Long histories are decimated to at most ``max_points`` points per series, always keeping the last epoch.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from core.game.events import Snapshot

MAX_POINTS = 400
"""Default cap on the points of one series."""

CHP_COLOR = "#1f77b4"
NOP_COLOR = "#ff7f0e"
BEST_COLOR = "#2ca02c"
BASELINE_COLOR = "#7f7f7f"
PLOTLY_CONFIG = {
    "displaylogo": False,
    "showSendToCloud": False,
    "showEditInChartStudio": False,
    "modeBarButtonsToRemove": ["sendDataToCloud", "editInChartStudio"],
    "responsive": True,
}
"""No "share chart" button: nothing the dashboard shows may be sent to an outside service."""


PLOTLY_SAFE_PURGE_JS = """
(() => {
  const guard = (P) => {
    if (!P || P.__purgeWaitsForDraw) return P;
    const react = P.react, purge = P.purge;
    P.react = function (gd, ...rest) {
      const drawn = react.call(this, gd, ...rest);
      gd.__drawing = Promise.resolve(drawn).then(() => {}, () => {});
      return drawn;
    };
    P.purge = function (gd) {
      const drawing = gd && gd.__drawing;
      if (drawing) {
        gd.__drawing = null;
        drawing.then(() => purge.call(P, gd));
        return gd;
      }
      return purge.call(this, gd);
    };
    P.__purgeWaitsForDraw = true;
    return P;
  };
  if (window.Plotly) { guard(window.Plotly); return; }
  let plotly;
  Object.defineProperty(window, "Plotly", {
    configurable: true, enumerable: true, get: () => plotly, set: (P) => { plotly = guard(P); },
  });
})();
"""
"""Run in the page before plotly.js (``dashboard.panel.results``): ``Plotly.purge`` waits for the figure's
unfinished draw.

viser's chart component calls ``Plotly.react`` without waiting for it and ``Plotly.purge`` when it unmounts.
While a page loads, its dock layout remounts a floating chart panel (an unplaced panel is placed again when
the next panel or tab arrives), often within the 0.1-1 s that plotly's first draw takes in a
software-rendered browser; the purge deletes ``gd._fullLayout`` and the draw's last step then reads it:
``Cannot read properties of undefined (reading '_redrawFromAutoMarginCount')``. Deferring
the purge of a detached chart until its draw settles removes the error and changes nothing else."""


REPLAY_MARK_COLOR = "#8232c8"
"""The replayed route's purple (``dashboard.tab_view.replay.REPLAY_COLOR``)."""

REPLAY_MARK_JS = """
(() => {
  const isEnergy = (layout) =>
    !!(layout && layout.title && String(layout.title.text || "").startsWith("Energy per epoch"));
  const mark = (epoch) => ({
    type: "line", name: "replayed epoch", xref: "x", x0: epoch, x1: epoch, yref: "paper", y0: 0, y1: 1,
    line: {color: "%(color)s", width: 2, dash: "dot"}, layer: "above",
    label: {text: "replay " + epoch, textangle: 0, textposition: "end", yanchor: "top", xanchor: "left",
            padding: 4, font: {size: 10, color: "%(color)s"}},
  });
  const install = () => {
    const P = window.Plotly;
    if (!P) { setTimeout(install, 250); return; }
    if (P.__replayMark) return;
    const react = P.react;
    P.react = function (gd, data, layout, ...rest) {
      if (isEnergy(layout)) {
        gd.__ownShapes = layout.shapes || [];
        const epoch = window.__replayEpoch;
        if (epoch !== null && epoch !== undefined) {
          layout = {...layout, shapes: [...gd.__ownShapes, mark(epoch)]};
        }
      }
      return react.call(this, gd, data, layout, ...rest);
    };
    P.__replayMark = (epoch) => {
      for (const gd of document.querySelectorAll(".js-plotly-plot")) {
        if (!gd._fullLayout || !isEnergy(gd.layout)) continue;
        const own = gd.__ownShapes || gd.layout.shapes || [];
        P.relayout(gd, {shapes: epoch === null ? own : [...own, mark(epoch)]});
      }
    };
    P.__replayMark(window.__replayEpoch === undefined ? null : window.__replayEpoch);
  };
  install();
})();
""" % {"color": REPLAY_MARK_COLOR}
"""Run once in a browser tab (its replay, ``dashboard.tab_view.replay``): the tab's energy chart draws a
dotted vertical line at the epoch it replays (``replay_mark_js``), whatever figure the server sends next.

The chart is shared by every tab, so the line is added in the page: ``Plotly.react`` (viser's redraw) adds
it to the figure's own shapes, and a new epoch moves it at once (``Plotly.relayout``). Waits for plotly.js
when the page has not loaded it yet."""


def replay_mark_js(epoch: int | None) -> str:
    """The script that marks ``epoch`` on the tab's energy chart (None: no mark, the tab is live)."""
    value = "null" if epoch is None else str(int(epoch))
    return (
        f"window.__replayEpoch = {value};"
        f" if (window.Plotly && window.Plotly.__replayMark) window.Plotly.__replayMark({value});"
    )


class FigureJson:
    """A ready figure dictionary that viser's ``add_plotly`` accepts in place of a ``go.Figure``.

    viser only calls ``to_json()`` on the figure; building the dictionary directly skips plotly's
    per-property validation, which would otherwise cost the training thread a few milliseconds a second.
    """

    def __init__(self, figure: dict[str, Any]) -> None:
        self.figure = {**figure, "config": {**PLOTLY_CONFIG, **figure.get("config", {})}}

    def to_json(self) -> str:
        return json.dumps(self.figure, allow_nan=False, separators=(",", ":"))


def decimate_indices(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread rows of ``n``, always including the first and last."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, max_points)).astype(np.int64))


def _finite_list(values: np.ndarray, digits: int = 6) -> list[float | None]:
    """JSON-safe list: non-finite values become None (a gap in the line)."""
    v = np.asarray(values, dtype=float)
    out: list[float | None] = []
    for x in v.tolist():
        out.append(float(f"{x:.{digits}g}") if np.isfinite(x) else None)
    return out


def _layout(title: str, y_title: str, game: int, **extra: Any) -> dict[str, Any]:
    """The layout; ``game`` is the axes' ``uirevision``: a new game drops the old axes.

    viser sets ``layout.uirevision`` to one constant, so a page keeps its zoom and axes across every update,
    games included; an axis' own ``uirevision`` overrides it, and a new value makes plotly forget the
    person's zoom and the ranges it has kept, and autorange the new game's data.
    """
    revision = f"game-{game}"  # a string: a falsy uirevision (0) would keep nothing, not even within a game
    layout: dict[str, Any] = {
        "title": {"text": title, "font": {"size": 13}, "x": 0.02, "xanchor": "left"},
        "margin": {"l": 56, "r": 16, "t": 34, "b": 70},
        "xaxis": {"title": {"text": "epoch", "standoff": 4}, "zeroline": False, "uirevision": revision},
        "yaxis": {"title": {"text": y_title}, "zeroline": False, "uirevision": revision},
        "legend": {"orientation": "h", "y": -0.36, "yanchor": "top", "x": 0, "font": {"size": 10}},
        "plot_bgcolor": "#ffffff",
        "paper_bgcolor": "#ffffff",
        "font": {"size": 11},
    }
    layout.update(extra)
    return layout


def _empty_axes(layout: dict[str, Any], y_range: tuple[float, float]) -> None:
    """Fixed axes for a figure with no data yet (a new game): with nothing to autorange, plotly would keep
    the previous game's ranges on an open page.

    The fixed ranges get an axis revision of their own (``game-N-empty``), so the game's first data is drawn
    under a new revision and autoranged. Under one shared revision plotly keeps the empty figure's
    "autorange off" as if the person had set it, and without the range the axes fall back to plotly's
    defaults (x -1..6, y -1..4): the curve is drawn off the chart."""
    layout["xaxis"]["range"] = [0, 1]
    layout["yaxis"]["range"] = list(y_range)
    for name, axis in layout.items():
        if name.startswith(("xaxis", "yaxis")) and "uirevision" in axis:
            axis["uirevision"] = f"{axis['uirevision']}-empty"


def best_energy_steps(routes, price) -> tuple[np.ndarray, np.ndarray]:
    """(epochs, energies in J) of a timeline's best routes (``Timeline.best_routes``): ``price(route)`` for
    each, e.g. ``snapshot.route_energy_j`` over its sorties."""
    epochs = np.array([r.epoch for r in routes], dtype=float)
    return epochs, np.array([float(price(r)) for r in routes], dtype=float)


def energy_figure(
    snapshot: Snapshot | None,
    baseline_energy_j: float | None = None,
    max_points: int = MAX_POINTS,
    game: int = 0,
    best_steps: tuple[np.ndarray, np.ndarray] | None = None,
) -> FigureJson:
    """E_total (kJ) per epoch of the running game, with the central-sink baseline as a reference line.

    ``game`` numbers the game drawn (its snapshot's game, ``TrainingThread.newest``): its axes start afresh
    with each game.
    ``best_steps`` = (epochs, energies in J): the best route from each of those epochs on, priced over its
    sorties (``best_energy_steps``); the "best so far" line then follows it, so that it ends at the status's
    best energy also when the route needs more than one battery. Without it (or before its first epoch) the
    best route is priced as one flight, as the training and greedy routes always are: their sortie split
    would need their routes, which the history does not keep (the legend says "one flight" when it matters).
    """
    data: list[dict[str, Any]] = []
    shapes: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    if snapshot is not None and snapshot.history.n:
        h = snapshot.history
        idx = decimate_indices(h.n, max_points)
        epoch = h.column("epoch")[idx]
        x = _finite_list(epoch)
        best_one_flight = np.asarray(snapshot.energy(h.column("best_tour_length")[idx]), dtype=float)
        best = best_one_flight
        if best_steps is not None and len(best_steps[0]):
            steps, energies = (np.asarray(a, dtype=float) for a in best_steps)
            at = np.searchsorted(steps, epoch, side="right") - 1
            best = np.where(at >= 0, energies[np.maximum(at, 0)], best_one_flight)
        split = not np.allclose(best, best_one_flight, rtol=1e-9, equal_nan=True)
        one = " (one flight)" if split else ""
        for name, col, color, width, dash in (
            (f"training route{one}", "tour_length", "#c7c7c7", 1, "solid"),
            (f"greedy route{one}", "greedy_tour_length", "#9467bd", 1.5, "solid"),
            ("best so far" + (" (over its sorties)" if split else ""), None, BEST_COLOR, 2.5, "solid"),
        ):
            energy_j = best if col is None else np.asarray(snapshot.energy(h.column(col)[idx]))
            energy_kj = energy_j / 1000.0
            data.append(
                {
                    "type": "scatter",
                    "mode": "lines",
                    "name": name,
                    "x": x,
                    "y": _finite_list(energy_kj),
                    "line": {"color": color, "width": width, "dash": dash},
                }
            )
    if baseline_energy_j is not None and np.isfinite(baseline_energy_j):
        level = float(baseline_energy_j) / 1000.0
        shapes.append(
            {
                "type": "line",
                "xref": "paper",
                "x0": 0,
                "x1": 1,
                "yref": "y",
                "y0": level,
                "y1": level,
                "line": {"color": BASELINE_COLOR, "width": 2, "dash": "dash"},
            }
        )
        annotations.append(
            {
                "xref": "paper",
                "x": 0.01,
                "xanchor": "left",
                "yref": "y",
                "y": level,
                "yanchor": "top",
                "text": f"central sinks {level:,.1f} kJ",
                "showarrow": False,
                "font": {"size": 10, "color": "#555555"},
                "bgcolor": "rgba(255,255,255,0.8)",
            }
        )
    layout = _layout("Energy per epoch (E_total, kJ)", "kJ", game, shapes=shapes, annotations=annotations)
    if not data:
        level = float(baseline_energy_j) / 1000.0 if shapes else None
        _empty_axes(layout, (0.0, 2.0 * level) if level else (0.0, 1.0))
    return FigureJson({"data": data, "layout": layout})


def utility_figure(snapshot: Snapshot | None, max_points: int = MAX_POINTS, game: int = 0) -> FigureJson:
    """Utility 1/E (1/MJ) of each partner's greedy route on its own epochs, and epsilon on a second axis
    (``game`` as in ``energy_figure``)."""
    data: list[dict[str, Any]] = []
    if snapshot is not None and snapshot.history.n:
        h = snapshot.history
        idx = decimate_indices(h.n, max_points)
        epoch = h.column("epoch")[idx]
        partner = h.column("partner")[idx]
        utility = 1e6 / np.asarray(snapshot.energy(h.column("greedy_tour_length")[idx]))
        epsilon = h.column("epsilon")[idx]
        for name, code, color in (("CHP utility", 0, CHP_COLOR), ("NOP utility", 1, NOP_COLOR)):
            mask = partner == code
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "name": name,
                    "x": _finite_list(epoch[mask]),
                    "y": _finite_list(utility[mask]),
                    "marker": {"color": color, "size": 3},
                }
            )
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "name": "ε (greedy probability)",
                "x": _finite_list(epoch),
                "y": _finite_list(epsilon),
                "yaxis": "y2",
                "line": {"color": "#d62728", "width": 1.5},
            }
        )
    layout = _layout(
        "Utility 1/E_total (1/MJ) and ε",
        "1/MJ",
        game,
        yaxis2={
            "title": {"text": "ε"},
            "overlaying": "y",
            "side": "right",
            "range": [0, 1.02],
            "dtick": 0.25,
            "showgrid": False,
            "uirevision": f"game-{game}",
        },
    )
    layout["margin"]["r"] = 44
    if not data:
        _empty_axes(layout, (0.0, 1.0))
    return FigureJson({"data": data, "layout": layout})
