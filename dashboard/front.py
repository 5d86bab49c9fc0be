"""The UAV-vs-sensors front in the dashboard: the sweep in its own thread, its texts, figure and export.

``FrontWorker`` runs ``core.routing.front.sweep_front`` in a thread of its own ("front"), never in the
drawing loop or a GUI callback: Sweep W only starts it, Cancel only sets its event (the sweep stops after the
point in progress). ``front_figure`` draws UAV energy (kJ) against network lifetime (collection rounds) as a
plotly dictionary (``dashboard.charts.FigureJson``): the swept points (hover: W, both energies, the
lifetime), the central-sink route and the running game's best route. ``front_document`` draws the same with
matplotlib as PNG, SVG or PDF. Nothing here imports viser.
"""

from __future__ import annotations

import io
import sys
import threading
from dataclasses import dataclass

import numpy as np

from core.model.params import GameParams, UavParams
from core.model.scenario import Scenario
from core.routing.front import DEFAULT_POINTS, DEFAULT_TIME_LIMIT_S, Front, FrontPoint, sweep_front
from core.routing.ledger import Side
from dashboard.charts import FigureJson

FRONT_COLOR = "#0f8b8d"
"""The swept points' teal (and the route a tab shows from them: ``dashboard.tab_view.front_view``)."""
CENTRAL_COLOR = "#7f7f7f"
GAME_COLOR = "#e1143c"
FRONT_TITLE = "UAV vs sensors: the front over W"


def settings_key(scenario: Scenario, uav: UavParams, params: GameParams) -> tuple:
    """What a front depends on: the deployment (and flight height), the UAV, the battery sorties, the fleet
    and the radio range (not the sensor weight: the sweep sets its own)."""
    return (
        id(scenario.positions),
        scenario.flight_height_m,
        uav,
        params.battery_sorties,
        params.uavs,
        params.radio_range_m,
    )


@dataclass(frozen=True)
class FrontState:
    """Where the sweep stands.

    Attributes:
        done, total: points swept so far, of the grid's.
        running: a sweep is under way.
        cancelling: Cancel was pressed and the point in progress is being finished.
        front: the last sweep's result (None: none finished or cancelled yet).
        error: why the last sweep failed (one line), or None.
        key: ``settings_key`` of what ``front`` was swept for.
    """

    done: int = 0
    total: int = 0
    running: bool = False
    cancelling: bool = False
    front: Front | None = None
    error: str | None = None
    key: tuple | None = None


class FrontWorker:
    """Sweeps W in a background thread, one sweep at a time (module docstring).

    Args:
        points: the grid's size.
        time_limit_s: PyVRP's budget per point (s).
        seed: PyVRP's seed.
        max_iterations: PyVRP's iterations per point instead of the time budget (the same front for a
            seed however busy the machine is; ``core.routing.front``).
    """

    def __init__(
        self,
        points: int = DEFAULT_POINTS,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        seed: int = 0,
        max_iterations: int | None = None,
    ) -> None:
        self.points, self.time_limit_s, self.seed = points, time_limit_s, seed
        self.max_iterations = max_iterations
        self._lock = threading.Lock()
        self._state = FrontState()
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def state(self) -> FrontState:
        with self._lock:
            return self._state

    def _set(self, **changes) -> None:
        with self._lock:
            self._state = FrontState(**{**self._state.__dict__, **changes})

    def start(self, scenario: Scenario, uav: UavParams, params: GameParams) -> str:
        """Start a sweep for these settings; the answer is one line (a sweep under way is not restarted)."""
        with self._lock:
            if self._state.running:
                return "A sweep is under way: wait for it or press Cancel."
            if scenario.distance != "euclidean":
                return "The front needs a metric scenario (metres) to price the sensors' radio energy."
            self._cancel = threading.Event()
            self._state = FrontState(done=0, total=self.points, running=True, front=None)
            cancel = self._cancel
        key = settings_key(scenario, uav, params)
        thread = threading.Thread(
            target=self._sweep, args=(scenario, uav, params, cancel, key), name="front", daemon=True
        )
        self._thread = thread
        thread.start()
        return f"Sweeping W over {self.points} points…"

    def cancel(self) -> str:
        """Stop the sweep after the point in progress."""
        with self._lock:
            if not self._state.running:
                return "No sweep is under way."
            self._cancel.set()
            self._state = FrontState(**{**self._state.__dict__, "cancelling": True})
        return "Cancelling after the point in progress…"

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the sweep ends; True if it did within ``timeout``."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    def close(self) -> None:
        self._cancel.set()

    def _sweep(
        self,
        scenario: Scenario,
        uav: UavParams,
        params: GameParams,
        cancel: threading.Event,
        key: tuple,
    ) -> None:
        def progress(done: int, total: int) -> None:
            self._set(done=done, total=total)

        try:
            front = sweep_front(
                scenario,
                uav,
                params,
                points=self.points,
                time_limit_s=self.time_limit_s,
                seed=self.seed,
                cancel=cancel,
                progress=progress,
                max_iterations=self.max_iterations,
            )
        except Exception as e:  # shown in the Front tab; the dashboard keeps running
            print(f"dashboard: the front's sweep failed: {type(e).__name__}: {e}", file=sys.stderr)
            self._set(running=False, cancelling=False, error=f"{type(e).__name__}: {e}")
            return
        self._set(running=False, cancelling=False, front=front, error=None, key=key, done=len(front.points))


def front_status(state: FrontState, current_key: tuple | None = None) -> str:
    """The Front tab's progress line."""
    if state.error:
        return f"The sweep failed: {state.error}"
    if state.running:
        if state.cancelling:
            return f"Cancelling… {state.done} of {state.total} points done."
        return f"Sweeping W: {state.done} of {state.total} points done…"
    front = state.front
    if front is None:
        return "Press **Sweep W** to solve the route for a range of sensor weights W."
    if front.cancelled:
        text = f"Sweep cancelled after {len(front.points)} of {state.total} points."
    else:
        ws = [p.sensor_weight for p in front.points]
        text = f"Swept {len(front.points)} of {len(front.weights)} points (W = 0 to {max(ws):.3g})."
    if current_key is not None and state.key != current_key:
        text += " The scenario, UAV or battery changed since: **Sweep W** again."
    return text


def point_label(point: FrontPoint) -> str:
    """A swept point as the Show point dropdown names it."""
    return f"W = {point.sensor_weight:.3g}: {point.uav_j / 1e3:,.1f} kJ, {point.lifetime_rounds:,} rounds"


CENTRAL_LABEL = "central nodes"


def _hover(point: FrontPoint | Side, name: str) -> str:
    return (
        f"{name}<br>UAV {point.uav_j / 1e3:,.1f} kJ<br>sensors {point.sensor_j:,.1f} J per round"
        f"<br>lifetime {point.lifetime_rounds:,} rounds"
    )


def front_figure(front: Front | None, game: Side | None = None) -> FigureJson:
    """UAV energy (kJ) against network lifetime (collection rounds): the swept points (ascending W), the
    central-sink route and the running game's best route (``game``: the ledger's side of it)."""
    data = []
    if front is not None and front.points:
        pts = front.points
        data.append(
            {
                "type": "scatter",
                "mode": "lines+markers",
                "name": "front (W swept)",
                "x": [p.lifetime_rounds for p in pts],
                "y": [round(p.uav_j / 1e3, 4) for p in pts],
                "customdata": [p.sensor_weight for p in pts],
                "text": [_hover(p, f"W = {p.sensor_weight:.3g}") for p in pts],
                "hoverinfo": "text",
                "line": {"color": FRONT_COLOR, "width": 1.5},
                "marker": {"color": FRONT_COLOR, "size": 8},
            }
        )
    if front is not None and front.central is not None:
        c = front.central
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "name": CENTRAL_LABEL,
                "x": [c.lifetime_rounds],
                "y": [round(c.uav_j / 1e3, 4)],
                "text": [_hover(c, "central nodes")],
                "hoverinfo": "text",
                "marker": {"color": CENTRAL_COLOR, "size": 11, "symbol": "diamond"},
            }
        )
    if game is not None:
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "name": "game's best route",
                "x": [game.lifetime_rounds],
                "y": [round(game.uav_j / 1e3, 4)],
                "text": [_hover(game, "game's best route")],
                "hoverinfo": "text",
                "marker": {"color": GAME_COLOR, "size": 12, "symbol": "star"},
            }
        )
    layout = {
        "title": {"text": FRONT_TITLE, "font": {"size": 13}, "x": 0.02, "xanchor": "left"},
        "margin": {"l": 56, "r": 12, "t": 30, "b": 70},
        "xaxis": {
            "title": {"text": "network lifetime (collection rounds)", "standoff": 4},
            "zeroline": False,
        },
        "yaxis": {"title": {"text": "UAV energy (kJ)"}, "zeroline": False},
        "legend": {"orientation": "h", "y": -0.32, "yanchor": "top", "x": 0, "font": {"size": 10}},
        "plot_bgcolor": "#ffffff",
        "paper_bgcolor": "#ffffff",
        "font": {"size": 11},
        "hovermode": "closest",
    }
    return FigureJson({"data": data, "layout": layout})


def front_document(front: Front, game: Side | None, fmt: str = "svg", title: str = "") -> bytes:
    """The front as a figure file (PNG, SVG or PDF; text stays text in the SVG): UAV energy against
    network lifetime, each swept point labelled with its W, the central-sink and the game's points."""
    if fmt not in ("svg", "pdf", "png"):
        raise ValueError(f"figure format must be 'svg', 'pdf' or 'png', got {fmt!r}")
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.0))
    ax = fig.add_subplot(1, 1, 1)
    pts = front.points
    if pts:
        x = np.array([p.lifetime_rounds for p in pts])
        y = np.array([p.uav_j / 1e3 for p in pts])
        ax.plot(x, y, color=FRONT_COLOR, lw=1.2)
        ax.scatter(x, y, color=FRONT_COLOR, s=30, label="front (W swept)", zorder=3)
        for p, xi, yi in zip(pts, x, y, strict=True):
            ax.annotate(
                f"W={p.sensor_weight:.3g}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7
            )
    if front.central is not None:
        c = front.central
        ax.scatter(
            [c.lifetime_rounds],
            [c.uav_j / 1e3],
            marker="D",
            s=50,
            color=CENTRAL_COLOR,
            label=CENTRAL_LABEL,
            zorder=4,
        )
    if game is not None:
        ax.scatter(
            [game.lifetime_rounds],
            [game.uav_j / 1e3],
            marker="*",
            s=120,
            color=GAME_COLOR,
            label="game's best route",
            zorder=5,
        )
    ax.set_xlabel("network lifetime (collection rounds)")
    ax.set_ylabel("UAV energy (kJ)")
    ax.set_title(title or FRONT_TITLE, fontsize=11, loc="left")
    ax.grid(True, color="#e5e8ec", lw=0.6)
    ax.legend(fontsize=8, frameon=False)
    fig.tight_layout()
    out = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
        fig.savefig(out, format=fmt, dpi=120)
    return out.getvalue()
