"""The live dashboard: one viser server, one training thread, one drawing loop.

    GUI callbacks (viser's thread pool) --post--> TrainingThread --owns--> StackelbergGame
                                                        | listener stores the newest Snapshot
    drawing loop (one thread) <---------reads-----------+
        scene nodes inside server.atomic() at <= scene_hz, the UAV pose at uav_hz,
        status text at status_hz (and at once when the state changes: paused, training, ...),
        plotly charts at chart_hz (decimated histories)

Security: the server binds ``config.host`` (127.0.0.1 unless the person asks otherwise), the share-URL
button is hidden and the server never opens a share tunnel, so no message from a browser can open a public
one (``LocalViserServer``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from core.game.events import Command, Pause, Resume, SetFlightHeight, Snapshot
from core.missions.exporters import render
from core.missions.importers import import_sensors
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.radio import SinkCandidates, sink_candidates
from core.model.scenario import Scenario, ScenarioError, generate_scenario, paper_scenario
from core.results import RouteResult
from core.runs.catalogue import RunInfo, list_runs, resumable_run
from core.solve import load_instance
from dashboard.access import ControlGuard
from dashboard.baseline import BaselineWorker, baseline_energy_j
from dashboard.comparisons import ComparisonWorker
from dashboard.ledger_texts import radio_range_applied, radio_range_named, radio_range_refusal
from dashboard.panel import ControlPanel, PanelConfig
from dashboard.panel.results import DEFAULT_LAYOUT
from dashboard.panel.runs_tab import LISTED_RUNS
from dashboard.scene_view import SceneView
from dashboard.tab_view import TabViews
from dashboard.tab_view.layout_view import aim_camera  # noqa: F401  (part of this module's interface)
from dashboard.texts import pending_settled, training_state
from dashboard.training import GameSettings, TrainingThread
from dashboard.view_options import ViewOptions

LOCALHOST = "127.0.0.1"


@dataclass(frozen=True)
class DashboardConfig:
    """How to start the dashboard (``run_dashboard.py`` builds one from its options)."""

    host: str = LOCALHOST
    """Interface to bind; anything but 127.0.0.1 exposes the dashboard to the network."""
    port: int = 8080
    """Port to ask for (viser takes the next free one if it is busy; 0: any free port)."""
    scenario: Scenario | None = None
    """The deployment; None: the paper's setting generated from ``scenario_seed``."""
    scenario_seed: int = 0
    algo: str = "gf-dueling"
    seed: int = 0
    game: GameParams = field(default_factory=GameParams)
    uav: UavParams = field(default_factory=UavParams)
    autostart: bool = True
    """Start training at once (False: wait for the Start button)."""
    scene_hz: float = 10.0
    """Most scene refreshes (route, sinks, drops) per second."""
    uav_hz: float = 10.0
    """UAV model pose updates per second (the drawing loop's rate). Every update makes each browser redraw
    the scene: cheap on a GPU, about 5 ms of CPU per frame and megapixel in a browser without one."""
    show_uav: bool = True
    """New browser tabs start with the UAV model shown (False: hidden until a tab ticks "UAV model" in its
    View tab)."""
    fly_uav: bool = False
    """New browser tabs start with the UAV model flying along the route (False: it waits at the route's
    start until a tab ticks "Fly the UAV along the route"). While no page flies it the model is not moved,
    so no browser redraws for it: a page without a GPU then draws only when the route or a sink changes."""
    training_nice: int = 0
    """The training thread's nice increment (Linux): above 0 it yields the CPU to a browser on the same
    machine, and to the server's own threads, whenever they compete (``training.lower_thread_priority``;
    run_dashboard.py's default is 10)."""
    status_hz: float = 4.0
    chart_hz: float = 1.0
    baseline_time_limit_s: float = 2.0
    """PyVRP's budget for the central-sink tour (background thread, once per deployment)."""
    max_upload_bytes: int = 5_000_000
    runs_root: Path | None = None
    """Record every game as a run folder under it (``core.runs.recorder``) and list them in the Runs tab;
    None: record nothing (``run_dashboard.py`` defaults to ``runs/``)."""
    resume_from: Path | None = None
    """Start by resuming this run folder from its last checkpoint instead of building a new game."""
    runs_hz: float = 0.2
    """Most re-reads of the runs list per second (it reads a few files of each listed run)."""
    verbose: bool = False
    """Let viser log every connection."""
    control_token: str | None = None
    """With a token, only pages that typed it (their Presenter folder) can change the run; the others watch
    (``dashboard.access``). None: every page controls the run."""


class LocalViserServer(viser.ViserServer):
    """A viser server that never opens a public share tunnel, whatever a browser sends.

    viser's websocket handlers for the share button call ``self.request_share_url()`` at the time of the
    request, so overriding that public method (and ``disconnect_share_url``) is enough: every request is
    counted in ``share_refused`` and answered None. The theme hides the button as well (``ControlPanel``).
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        self.share_refused = 0
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def request_share_url(self, verbose: bool = True) -> str | None:
        self.share_refused += 1
        return None

    def disconnect_share_url(self) -> None:
        return None


class DashboardApp:
    """The running dashboard. Build it (the server starts at once), open ``url``, ``close()`` at the end."""

    def __init__(self, config: DashboardConfig | None = None) -> None:
        self.config = config = config or DashboardConfig()
        scenario = config.scenario or paper_scenario(config.scenario_seed)
        self._lock = threading.Lock()
        self._status_lock = threading.Lock()
        self._pending: str | None = None
        """A click on Pause ("pause") or Resume ("resume") the game has not answered yet (shown at once)."""
        self.settings = GameSettings(
            scenario=scenario, algo=config.algo, seed=config.seed, uav=config.uav, game=config.game
        )
        self.view = ViewOptions(show_uav=config.show_uav, fly_uav=config.fly_uav)
        self.server = LocalViserServer(host=config.host, port=config.port, verbose=config.verbose)
        self.baseline = BaselineWorker(config.baseline_time_limit_s, seed=config.seed)
        self.baseline.request(scenario, config.game.radio_range_m)
        self.comparisons = ComparisonWorker()
        """The best route against the central-sink route (ledger, breakdown), priced in the background."""
        first = dataclasses.replace(self.settings, resume_from=config.resume_from)
        self.panel: ControlPanel | None = None
        self.trainer = TrainingThread(
            first,
            autostart=config.autostart,
            runs_root=config.runs_root,
            on_resume=self._adopt_resumed,
            nice=config.training_nice,
        )
        try:
            self.scene = SceneView(self.server)
            with self.server.atomic():
                self.scene.set_scenario(scenario, self.view)
            self._frame_camera()
            self.panel = ControlPanel(
                self.server,
                self,
                PanelConfig(config.scenario_seed, config.max_upload_bytes, config.runs_root),
            )
            self._show_grid(scenario)
            self.access = ControlGuard(self.server, config.control_token)
            self.access.install()
            results = self.panel.results
            self.tabs = TabViews(
                self.server, self, self.panel.view_tab, results.comparison_tab, results.panels
            )
        except BaseException:
            self.trainer.close()
            self.comparisons.close()
            self.server.stop()
            raise
        self.draw_error: str | None = None
        self.frames = 0
        """Drawing-loop iterations so far (for tests and the benchmark)."""
        self._stop = threading.Event()
        self._loop = threading.Thread(target=self._draw_loop, name="drawing", daemon=True)
        self._loop.start()

    # ------------------------------------------------------------------ facts

    @property
    def port(self) -> int:
        """The port actually bound (viser moves on to the next one when the asked one is busy)."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        shown = "localhost" if host in ("0.0.0.0", "::") else host
        return f"http://{shown}:{self.port}"

    @property
    def latest(self) -> Snapshot | None:
        return self.trainer.latest

    # ------------------------------------------------------------------ actions (GUI callbacks call these)

    def post(self, command: Command) -> None:
        self.trainer.post(command)

    def start(self) -> None:
        """Begin training; after the end (or an error) a new game is built from the settings and started."""
        snap = self.trainer.latest
        if snap is None or snap.done or self.trainer.build_error:
            self._pending = None
            self.trainer.reset(self.settings, autostart=True)
        else:
            self.resume()

    def pause(self) -> None:
        """Pause the game; every page's status says "pausing" at once, "paused" once the game applied it
        (between two epochs)."""
        self.trainer.post(Pause())
        self._pending = "pause"
        self.show_status()

    def resume(self) -> None:
        self.trainer.post(Resume())
        self._pending = "resume"
        self.show_status()

    def show_status(self) -> None:
        """Redraw the status block from the newest snapshot and the pending click (any thread; the
        drawing loop calls it too, so one lock keeps an older text from overwriting a newer one)."""
        panel = self.panel
        if panel is None:
            return
        with self._status_lock:
            snap, error = self.trainer.latest, self.trainer.build_error
            if pending_settled(self._pending, training_state(snap, error)):
                self._pending = None
            panel.refresh_status(snap, error, self._pending)

    def reset(self, autostart: bool = False) -> None:
        """A new game from the current settings (it waits for Start unless ``autostart``)."""
        self._pending = None
        self.baseline.request(self.settings.scenario, self.settings.game.radio_range_m)
        self.trainer.reset(self.settings, autostart=autostart)

    def runs(self) -> list[RunInfo]:
        """The most recent recorded runs, newest first (none without ``config.runs_root``)."""
        if self.config.runs_root is None:
            return []
        return list_runs(self.config.runs_root, limit=LISTED_RUNS)

    def resume_run(self, run_dir: str | Path) -> RunInfo:
        """Replace the current game by a recorded run, resumed from its checkpoint, and train it.

        The run is checked first; one that cannot be resumed raises ``ValueError`` (``RunError``) in one
        line and the current game is untouched.
        """
        info = resumable_run(run_dir)
        self._pending = None
        self.trainer.reset(dataclasses.replace(self.settings, resume_from=info.path), autostart=True)
        return info

    def _adopt_resumed(self, settings: GameSettings) -> None:
        """(Training thread) a resumed run's game was built: its settings are what Reset rebuilds now."""
        with self._lock:
            self.settings = settings
        self.baseline.request(settings.scenario, settings.game.radio_range_m)
        panel = self.panel
        if panel is not None:
            try:
                panel.show_settings(settings)
            except Exception as e:  # a GUI hiccup must not stop the training thread
                print(f"dashboard: showing the resumed settings failed: {e}", file=sys.stderr)

    def update_settings(self, **changes: object) -> GameSettings:
        with self._lock:
            self.settings = dataclasses.replace(self.settings, **changes)
            return self.settings

    def check_radio_range(self, radio_range_m: float | None) -> tuple[GameParams, SinkCandidates]:
        """The game's parameters held to ``radio_range_m`` and its sink candidates, changing nothing; a
        range that leaves a cluster without a candidate raises ValueError naming them and the smallest
        range that gives every cluster one."""
        game = dataclasses.replace(self.settings.game, radio_range_m=radio_range_m)  # validates the number
        scenario = self.settings.scenario
        candidates = sink_candidates(scenario, radio_range_m)
        if candidates.uncovered:
            raise ValueError(radio_range_refusal(candidates, scenario))
        return game, candidates

    def set_radio_range(self, radio_range_m: float | None) -> str:
        """Hold every sink to a radio range (None: unlimited) and start a new game on the same scenario.

        A range changes the CHP's action space (the sink candidates) and the central nodes, so the game in
        progress cannot carry on honestly: a new game is built (and trains at once if this one was
        training) and the central baseline is recomputed for the range. A range that leaves a cluster
        without a candidate raises ValueError naming it, and nothing changes.
        """
        game, candidates = self.check_radio_range(radio_range_m)
        scenario = self.settings.scenario
        snap = self.trainer.latest
        training = snap is not None and not snap.paused and not snap.done
        self.update_settings(game=game)
        self.reset(autostart=training)
        what = radio_range_named(radio_range_m)
        return radio_range_applied(what, int(candidates.mask.sum()), scenario.num_sensors, training)

    def set_flight_height(self, height_m: float) -> None:
        with self._lock:
            self.settings = dataclasses.replace(
                self.settings, scenario=self.settings.scenario.with_height(height_m)
            )
        self.trainer.post(SetFlightHeight(height_m))

    def set_view(self, **changes: object) -> None:
        with self._lock:
            self.view = dataclasses.replace(self.view, **changes)

    def use_scenario(self, scenario: Scenario) -> None:
        """Switch to another deployment: a new game (waiting for Start) and a new baseline."""
        self.update_settings(scenario=scenario)
        self.reset(autostart=False)

    def new_scenario(self, params: ScenarioParams, seed: int) -> Scenario:
        scenario = generate_scenario(
            params,
            np.random.default_rng(seed),
            name=f"generated-{params.num_clusters}x{params.num_sensors}-seed{seed}",
        )
        self.use_scenario(scenario)
        return scenario

    def load_scenario_bytes(self, name: str, content: bytes) -> Scenario:
        """A scenario JSON or GTSPLIB file uploaded from the browser; raises ValueError naming the problem."""
        safe = Path(name).name or "scenario.json"
        with tempfile.TemporaryDirectory(prefix="dashboard-upload-") as tmp:
            path = Path(tmp) / safe
            path.write_bytes(content)
            try:
                scenario = load_instance(str(path))
            except (ValueError, OSError) as e:
                raise ValueError(str(e).replace(f"{tmp}/", "")) from None
        self.use_scenario(scenario)
        return scenario

    def load_sensors_bytes(self, name: str, content: bytes, num_clusters: int, seed: int = 0) -> Scenario:
        """Sensor positions (CSV / GeoJSON) uploaded from the browser, clustered by k-means if needed."""
        safe = Path(name).name or "sensors.csv"
        h = self.settings.scenario.flight_height_m
        with tempfile.TemporaryDirectory(prefix="dashboard-upload-") as tmp:
            path = Path(tmp) / safe
            path.write_bytes(content)
            try:
                try:
                    scenario = import_sensors(path, seed=seed, flight_height_m=h)
                except ScenarioError as e:
                    if "no clusters" not in str(e):
                        raise
                    scenario = import_sensors(path, num_clusters=num_clusters, seed=seed, flight_height_m=h)
            except (ValueError, OSError) as e:
                raise ValueError(str(e).replace(f"{tmp}/", "")) from None
        self.use_scenario(scenario)
        return scenario

    def result(self) -> RouteResult:
        """The game's best route as the solver's result (``core.missions.exporters`` reads its document)."""
        snap = self.trainer.latest
        if snap is None:
            raise ValueError("no route yet")
        return RouteResult.from_snapshot(snap)

    def export_plan(self, fmt: str) -> tuple[str, bytes]:
        """(file name, bytes) of the best route in ``fmt`` ("plan", "geojson" or "csv")."""
        result = self.result()
        snap = self.trainer.latest
        text = render(fmt, result.to_dict(), snap.scenario, snap.uav)
        stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in snap.scenario.name)
        return f"{stem}-{snap.algo}.{fmt}", text.encode("utf-8")

    # ------------------------------------------------------------------ drawing loop

    def _show_grid(self, scenario: Scenario) -> None:
        """The legend's grid sizes for the deployment drawn (the scene's frame)."""
        self.panel.view.show_grid(self.scene.frame.cell, scenario.distance == "euclidean")

    def _frame_camera(self) -> None:
        """Aim the camera of every open page, and of pages opened later, at the whole ground: framed in
        the scene band between the floating panels (``dashboard.layout``; each page's own, once it has
        reported its canvas)."""
        layout = DEFAULT_LAYOUT
        position, look_at = self.scene.camera_pose(
            aspect=layout.width / layout.height, view_box=layout.view_box()
        )
        cam = self.server.initial_camera
        cam.fov = np.deg2rad(45.0)
        cam.look_at = look_at
        cam.position = position
        cam.up = (0.0, 0.0, 1.0)
        tabs = getattr(self, "tabs", None)  # none yet while the app is being built
        if tabs is not None:
            tabs.aim_cameras()

    def _draw_loop(self) -> None:
        cfg = self.config
        period = 1.0 / cfg.uav_hz
        last = {"scene": 0.0, "status": 0.0, "chart": 0.0, "runs": 0.0}
        drawn = {"version": -1, "view": None, "baseline": None, "chart_version": -1, "chart_baseline": None}
        shown_error: str | None = None
        previous = time.perf_counter()
        while not self._stop.wait(max(0.0, period - (time.perf_counter() - previous))):
            now = time.perf_counter()
            dt, previous = now - previous, now
            try:
                game, snap = self.trainer.newest()  # the chart's axes are numbered by the snapshot's game
                view = self.view
                baseline = (
                    self.baseline.result(snap.scenario, snap.params.radio_range_m)
                    if snap is not None
                    else None
                )
                state = training_state(snap, self.trainer.build_error, self._pending)
                if state != drawn.get("state"):  # Pause / Resume / the end: shown now, not at the next tick
                    drawn["state"] = state
                    self.show_status()
                if snap is not None:
                    self.scene.sorties(snap, view)  # the split, before the atomic block (pages wait in it)
                    with self.server.atomic():
                        changed = (
                            self.trainer.version != drawn["version"]
                            or view is not drawn["view"]
                            or baseline is not drawn["baseline"]
                        )
                        if changed and now - last["scene"] >= 1.0 / cfg.scene_hz:
                            drawn.update(version=self.trainer.version, view=view, baseline=baseline)
                            last["scene"] = now
                            if self.scene.update(snap, baseline, view):
                                self._frame_camera()
                                self._show_grid(snap.scenario)
                                self.panel.sync_height(snap.scenario.flight_height_m)
                                self.panel.sync_wind(snap.scenario.wind)
                            self.scene.set_layer_visibility(view)
                        if self.tabs.shared_uav_shown():  # no page flies it: no pose updates, no redraws
                            # Some page flies it, whatever new pages start with (the shared view's default).
                            flying = dataclasses.replace(
                                view, show_game_route=True, show_uav=True, fly_uav=True
                            )
                            self.scene.advance_uav(dt, snap.uav.speed_mps, flying)
                comparison = self.comparisons.latest_for(snap, baseline)  # priced in the background
                if snap is not None:
                    self.tabs.refresh(snap, baseline, dt, now, comparison)  # each tab's own view and replay
                if now - last["status"] >= 1.0 / cfg.status_hz:
                    last["status"] = now
                    self.show_status()
                    error = (
                        self.baseline.error(snap.scenario, snap.params.radio_range_m)
                        if snap is not None
                        else None
                    )
                    self.panel.refresh_comparison(snap, baseline, error, comparison)
                    self.panel.refresh_sorties(snap)
                if cfg.runs_root is not None and now - last["runs"] >= 1.0 / cfg.runs_hz:
                    last["runs"] = now
                    self.panel.refresh_runs(self.runs())
                if now - last["chart"] >= 1.0 / cfg.chart_hz and (
                    self.trainer.version != drawn["chart_version"] or baseline is not drawn["chart_baseline"]
                ):
                    last["chart"] = now
                    drawn.update(chart_version=self.trainer.version, chart_baseline=baseline)
                    level = baseline_energy_j(snap, baseline) if (snap and baseline) else None
                    self.panel.refresh_charts(snap, level, game, self.trainer.timeline)
                error = (snap.error if snap is not None else None) or self.trainer.build_error
                if error and error != shown_error:
                    self._notify_all("Training stopped", f"{error}. The server keeps running; press Reset.")
                shown_error = error
                self.frames += 1
            except Exception as e:  # the loop must outlive any drawing bug; say it once
                message = f"{type(e).__name__}: {e}"
                if message != self.draw_error:
                    self.draw_error = message
                    print(f"dashboard: drawing failed: {message}\n{traceback.format_exc()}", file=sys.stderr)

    def _notify_all(self, title: str, body: str) -> None:
        for client in list(self.server.get_clients().values()):
            with contextlib.suppress(Exception):  # a client that just closed its tab
                client.add_notification(title, body, color="red", with_close_button=True)

    # ------------------------------------------------------------------ end

    def close(self) -> None:
        """Stop drawing and training, then the server."""
        self._stop.set()
        self._loop.join(2.0)
        self.tabs.close()
        self.comparisons.close()
        self.trainer.close()
        self.server.stop()


def scenario_summary(scenario: Scenario) -> str:
    return (
        f"{scenario.name}: {scenario.num_sensors} sensors in {scenario.num_clusters} clusters, "
        f"h = {scenario.flight_height_m:g} m"
        + ("" if scenario.has_base else ", no base station")
        + (f", {scenario.num_sites - 1} launch site(s)" if scenario.num_sites > 1 else "")
    )


__all__ = [
    "LOCALHOST",
    "DashboardApp",
    "DashboardConfig",
    "LocalViserServer",
    "aim_camera",
    "scenario_summary",
]
