"""The control panel: viser GUI elements whose callbacks only validate input and post commands.

Every element is created on ``server.gui``, so all tabs share (and can change) the same state. A callback
never touches the game: it validates the value by building the core's parameter dataclass (whose
``ValueError`` names the field), then posts a command through the app (``DashboardApp``). A refused value
is shown in the tab's message line and as a notification to the browser that sent it, and nothing is
posted, so the current run is untouched.

The texts of the status block and the "Limbic vs central" panel are pure functions of a snapshot
(``status_markdown``, ``comparison_markdown``) so they can be tested without a server.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from core.game.events import (
    Pause,
    SetAgentParam,
    SetEpsilonGrowth,
    SetLearningRate,
    SetUavParams,
    Snapshot,
    StepRound,
)
from core.game.game import ALGORITHM_LABELS
from core.model.energy import energy_conserving_percent
from core.model.params import AgentParams, ScenarioParams, UavParams, chp_defaults, nop_defaults
from core.runs.recorder import RunInfo
from dashboard.baseline import CentralBaseline
from dashboard.charts import energy_figure, utility_figure
from dashboard.scene import sink_offsets_m

if TYPE_CHECKING:
    from dashboard.app import DashboardApp
    from dashboard.training import GameSettings

DASHBOARD_ALGORITHMS = ("gf-dueling", "gf-dqn")
"""The game's two variants (the CHP plays); the baselines of section 5.1 are drawn as the central route."""
PAPER_LEARNING_RATES = (0.01, 0.004, 0.002, 0.001, 0.0004, 0.00004)
"""Every learning rate of the paper's Table 1 and section 5 (marked on the sliders, typed exactly in the fields)."""
LR_LOG_MIN, LR_LOG_MAX = -5.0, -1.0
MEGA = 1e6
NO_RUNS = "(no runs)"
"""The runs dropdown's only option while no run is recorded."""


def format_energy(joules: float | None) -> str:
    """'123.4 kJ' (or MJ above 10 MJ); '-' when unknown."""
    if joules is None or not np.isfinite(joules):
        return "–"
    if abs(joules) >= 1e7:
        return f"{joules / 1e6:,.2f} MJ"
    return f"{joules / 1e3:,.1f} kJ"


def format_length(length: float, unit_is_metre: bool = True) -> str:
    if not np.isfinite(length):
        return "–"
    if unit_is_metre:
        return f"{length / 1000:,.2f} km" if length >= 1000 else f"{length:,.0f} m"
    return f"{length:,.0f}"


def format_rate(value: float) -> str:
    """A learning rate as typed: 0.004, 0.0004, 4e-05 -> '0.00004'."""
    return f"{value:.8f}".rstrip("0").rstrip(".") if value >= 1e-8 else f"{value:g}"


def training_state(snapshot: Snapshot | None, build_error: str | None = None) -> str:
    """One of 'error', 'finished', 'paused', 'training', 'waiting'."""
    if build_error:
        return "error"
    if snapshot is None:
        return "waiting"
    if snapshot.error:
        return "error"
    if snapshot.done:
        return "finished"
    if snapshot.paused:
        return "paused" if snapshot.epoch else "ready"
    return "training"


_STATE_TEXT = {
    "error": "⛔ **stopped by an error**",
    "finished": "✅ **finished**",
    "paused": "⏸ **paused**",
    "ready": "⏹ **ready**: press Start",
    "training": "▶️ **training**",
    "waiting": "… building the game",
}


def status_markdown(snapshot: Snapshot | None, build_error: str | None = None) -> str:
    """The status block: state, round, partner, epoch, epsilon, best energy, equilibrium, steps/s."""
    state = training_state(snapshot, build_error)
    lines = [f"State: {_STATE_TEXT[state]}"]
    if build_error:
        lines.append(f"\nThe game could not be built: `{build_error}`. Fix the settings and press Reset.")
    if snapshot is None:
        return "\n\n".join(lines)
    s = snapshot
    eps_now = s.epsilon_chp if s.partner == "CHP" else s.epsilon_nop
    metric = s.scenario.distance == "euclidean"
    lines += [
        f"Game round: **{s.round + 1}** · training: **{s.partner}** ({ALGORITHM_LABELS.get(s.algo, s.algo)})",
        f"Epoch: **{s.epoch}** (CHP {s.chp_epochs} · NOP {s.nop_epochs} / {s.nop_epoch_budget})",
        f"ε now: **{eps_now:.3f}** (CHP {s.epsilon_chp:.3f} · NOP {s.epsilon_nop:.3f})",
        f"Best energy: **{format_energy(s.best_energy_j)}** (tour {format_length(s.best_tour_length, metric)})"
        f" · current {format_energy(s.energy_j)}",
        f"Nash equilibrium: **{'reached' if s.equilibrium else 'not yet'}**"
        + (
            f" ({s.equilibria}; playing on from a perturbed copy)"
            if s.equilibria > 1 or (s.equilibria and not s.done)
            else ""
        ),
        f"Steps/s: **{s.steps_per_s:,.0f}** · LR_CHP {format_rate(s.learning_rate_chp)}"
        f" · LR_NOP {format_rate(s.learning_rate_nop)}",
    ]
    if s.error:
        lines.append(f"⛔ Error: `{s.error}` (the server keeps running; press Reset)")
    if s.notice:
        lines.append(f"⚠️ {s.notice}")
    return "\n\n".join(lines)


def comparison_markdown(
    snapshot: Snapshot | None, baseline: CentralBaseline | None, baseline_error: str | None = None
) -> str:
    """Central-sink route (baseline) vs the game's best route: energies, saving, and sinks moved per cluster."""
    if snapshot is None:
        return "…"
    s = snapshot
    metric = s.scenario.distance == "euclidean"
    game_j = s.best_energy_j
    if baseline is None:
        central = "error: " + baseline_error if baseline_error else "computing…"
        saving = "–"
        central_len = "–"
    else:
        central_j = float(s.energy(baseline.tour_length))
        central = format_energy(central_j)
        central_len = format_length(baseline.tour_length, metric)
        saving = f"**{energy_conserving_percent(central_j, game_j):+.2f} %**"
    offsets = sink_offsets_m(s.scenario, s.best_heads)
    moved = s.best_heads != s.scenario.central_nodes
    unit = "m" if metric else "units"
    rows = []
    for k in range(s.scenario.num_clusters):
        where = f"moved {offsets[k]:,.0f} {unit} off centre" if moved[k] else "at the central node"
        rows.append(
            f"| C{int(s.scenario.cluster_ids[k])} | {int(s.scenario.node_ids[s.best_heads[k]])} | {where} |"
        )
    method = f" ({baseline.method})" if baseline is not None else ""
    return "\n".join(
        [
            "| | Central sinks (baseline) | Game's sinks (limbic) |",
            "|:--|--:|--:|",
            f"| Energy E_total | {central} | **{format_energy(game_j)}** |",
            f"| Tour length | {central_len} | {format_length(s.best_tour_length, metric)} |",
            "",
            f"Energy saving of the game's best route: {saving}",
            "",
            f"Central-sink route: the best tour through every cluster's central node{method}; same UAV and "
            "height. The game's side is its best route so far.",
            "",
            f"**{int(moved.sum())} of {len(moved)}** clusters moved their sink off the centre:",
            "",
            "| Cluster | Sink node | Where |",
            "|:--|:-:|:--|",
            *rows,
        ]
    )


def runs_markdown(runs: list[RunInfo]) -> str:
    """The Runs tab's table: name, status, epochs, best energy and last write of each run, newest first."""
    if not runs:
        return "No runs recorded yet."
    rows = [
        f"| {r.name} | {r.status} | {r.epochs} | {format_energy(r.best_energy_j)} | "
        f"{time.strftime('%m-%d %H:%M:%S', time.localtime(r.modified))} |"
        for r in runs
    ]
    return "\n".join(["| Run | Status | Epochs | Best energy | Modified |", "|:--|:--|--:|--:|:--|", *rows])


LEGEND = """\
<span style="color:#1f5ad2">━━</span> UAV route (game) at height h, with drop lines to the sinks<br/>
<span style="color:#7d7d7d">━━</span> central-sink route (baseline)<br/>
<span style="color:#e1143c">◆</span> sink moved off the centre (red line: how far) · <span style="color:#282828">◆</span> sink at the centre<br/>
<span style="color:#6e6e6e">◯</span> the cluster's central node · ● sensors, coloured by cluster, with their outline<br/>
■ base station · grid: 500 m cells, 1 km sections · heights drawn × the View tab's exaggeration (default 3)
"""


class ControlPanel:
    """Builds the GUI on ``server.gui`` and wires it to ``app``; keeps the handles the tests read and set."""

    def __init__(self, server: viser.ViserServer, app: DashboardApp) -> None:
        self.server = server
        self.app = app
        self.gui = server.gui
        self._local = threading.local()
        settings = app.settings
        chp = settings.chp or chp_defaults(settings.algo == "gf-dueling")
        nop = settings.nop or nop_defaults(settings.algo == "gf-dueling")
        gui = self.gui
        gui.configure_theme(
            show_share_button=False,
            control_width="large",
            dark_mode=False,
            brand_color=(20, 90, 210),
            show_logo=False,
        )
        gui.set_panel_label("UAV-WSN game: CHP × NOP")

        self.status = gui.add_markdown(status_markdown(None))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
            self.start = gui.add_button("Start", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button("Pause", color="yellow", icon=viser.Icon.PLAYER_PAUSE)
            self.resume = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
            self.step_round = gui.add_button("Step one game round", icon=viser.Icon.PLAYER_SKIP_FORWARD)
            self.reset = gui.add_button("Reset", color="red", icon=viser.Icon.REFRESH)
            self.algo = gui.add_dropdown(
                "Algorithm",
                [ALGORITHM_LABELS[a] for a in DASHBOARD_ALGORITHMS],
                initial_value=ALGORITHM_LABELS[settings.algo],
            )
            self.seed = gui.add_number("Seed", int(settings.seed), step=1)
            self.nop_epochs = gui.add_number("NOP epoch budget", int(settings.game.nop_epochs), step=1)
            self.rounds = gui.add_number("Game rounds", int(settings.game.rounds), step=1)
            self.local_search = gui.add_checkbox(
                "Local search",
                bool(settings.game.local_search),
                hint="Finish each partner's answer by 2-opt/Or-opt and exact sinks (off: the paper's learners alone)",
            )
            self.play_on = gui.add_checkbox(
                "Play on after an equilibrium",
                bool(settings.game.restart_at_equilibrium),
                hint="Restart from a perturbed copy of the best route while budget is left (off: stop at the first)",
            )
            gui.add_markdown(
                "Algorithm, seed, budget, rounds and the two switches apply on **Reset** (or Start after the end)."
            )
            self.run_message = gui.add_markdown("")
        with tabs.add_tab("Learning", viser.Icon.BRAIN):
            self.lr: dict[str, tuple[Any, Any]] = {}
            self.eps_growth: dict[str, Any] = {}
            self.gamma: dict[str, Any] = {}
            self.batch: dict[str, Any] = {}
            self.target_interval: dict[str, Any] = {}
            for partner, params in (("CHP", chp), ("NOP", nop)):
                with gui.add_folder(
                    f"{partner} ({'cluster heads' if partner == 'CHP' else 'visiting order'})"
                ):
                    self._agent_controls(partner, params)
            gui.add_markdown(
                "LR and ε decay apply to the running training at once; the slider is log10(LR), "
                "the field takes exact values (Table 1: 0.001, 0.004, 0.01, 0.0004, 0.00004 ...)."
            )
            self.learning_message = gui.add_markdown("")
        with tabs.add_tab("UAV", viser.Icon.DRONE):
            self._uav_controls(settings.uav, settings.scenario.flight_height_m)
        with tabs.add_tab("Scenario", viser.Icon.MAP_2):
            self._scenario_controls()
        with tabs.add_tab("Mission", viser.Icon.FILE_EXPORT):
            self._mission_controls()
        with tabs.add_tab("Runs", viser.Icon.HISTORY):
            self._runs_controls()
        with tabs.add_tab("View", viser.Icon.EYE):
            self._view_controls()

        # The comparison docks under the controls; the two charts float over the lower part of the scene,
        # which the camera leaves free (a 7 km x 2 km area fills only the top of a landscape view).
        server.gui.main_panel.dock_right()
        server.gui.main_panel.set_width(430)
        self.results_panel = gui.add_panel()
        with self.results_panel.add_tab("Limbic vs central", viser.Icon.SCALE):
            self.show_routes = gui.add_button_group("Show in the scene", ("Game", "Central", "Both"))
            self.comparison = gui.add_markdown("computing…")
        self.results_panel.dock_below(server.gui.main_panel)
        self.energy_panel = gui.add_panel()
        with self.energy_panel.add_tab("Energy per epoch", viser.Icon.CHART_LINE):
            self.energy_chart = gui.add_plotly(energy_figure(None), aspect=0.5)
        self.energy_panel.float(x=12, y=-12, width=560, height=330)
        self.utility_panel = gui.add_panel()
        with self.utility_panel.add_tab("Utility & ε", viser.Icon.CHART_DOTS):
            self.utility_chart = gui.add_plotly(utility_figure(None), aspect=0.5)
        self.utility_panel.float(x=-12, y=-12, width=560, height=330)
        self._wire()

    # ------------------------------------------------------------------ building blocks

    def _agent_controls(self, partner: str, params: AgentParams) -> None:
        gui = self.gui
        marks = tuple((math.log10(v), f"{v:g}") for v in (1e-5, 1e-4, 1e-3, 1e-2, 1e-1))
        slider = gui.add_slider(
            f"log10 LR_{partner}",
            min=LR_LOG_MIN,
            max=LR_LOG_MAX,
            step=0.01,
            initial_value=round(math.log10(params.learning_rate), 2),
            marks=marks,
        )
        number = gui.add_number(f"LR_{partner}", float(params.learning_rate), step=1e-6, min=1e-6, max=1.0)
        self.lr[partner] = (slider, number)
        self.eps_growth[partner] = gui.add_number(
            f"ε decay (growth) {partner}", float(params.epsilon_growth), step=1e-6, min=1.0, max=2.0
        )
        self.gamma[partner] = gui.add_number(f"γ {partner}", float(params.gamma), step=0.01, min=0.0, max=1.0)
        self.batch[partner] = gui.add_number(f"Batch size {partner}", int(params.batch_size), step=1)
        self.target_interval[partner] = gui.add_number(
            f"Target update {partner}", int(params.target_update_interval), step=1
        )

    def _uav_controls(self, uav: UavParams, height_m: float) -> None:
        gui = self.gui
        # (field, label, scale shown/stored, step); values are shown in the label's unit.
        self._uav_fields: list[tuple[str, float]] = []
        self.uav: dict[str, Any] = {}
        for name, label, scale, step in (
            ("mass_kg", "Mass m (kg)", 1.0, 0.01),
            ("propeller_radius_m", "Propeller radius r_p (m)", 1.0, 0.001),
            ("num_propellers", "Propellers n_p", 1.0, 1),
            ("air_density", "Air density ρ (kg/m³)", 1.0, 0.001),
            ("speed_mps", "Speed v_UAV (m/s)", 1.0, 0.1),
            ("max_speed_mps", "v_max (m/s)", 1.0, 0.1),
            ("max_power_w", "P_max (W)", 1.0, 0.1),
            ("idle_power_w", "P_idle (W)", 1.0, 0.1),
            ("data_volume_bits", "Data per cluster (Mbit)", MEGA, 0.01),
            ("transmission_rate_bps", "Transmission rate (Mbit/s)", MEGA, 0.01),
        ):
            value = getattr(uav, name) / scale
            initial = int(value) if name == "num_propellers" else float(value)
            self.uav[name] = gui.add_number(label, initial, step=step)
            self._uav_fields.append((name, scale))
        self.height = gui.add_number("Flight height h (m)", float(height_m), step=1.0)
        self.uav_message = gui.add_markdown("")

    def _scenario_controls(self) -> None:
        gui = self.gui
        p = ScenarioParams()
        self.scenario_fields = {
            "num_sensors": gui.add_number("Sensors", p.num_sensors, step=1),
            "num_clusters": gui.add_number("Clusters K", p.num_clusters, step=1),
            "width_m": gui.add_number("Area width (m)", p.width_m, step=10.0),
            "depth_m": gui.add_number("Area depth (m)", p.depth_m, step=10.0),
            "cluster_spread_m": gui.add_number("Cluster spread σ (m)", p.cluster_spread_m, step=1.0),
        }
        self.scenario_seed = gui.add_number("Scenario seed", int(self.app.config.scenario_seed), step=1)
        self.new_scenario = gui.add_button("New scenario", icon=viser.Icon.MAP_PIN)
        gui.add_markdown("New scenario rebuilds the deployment and resets training.")
        self.load_scenario = gui.add_upload_button(
            "Load scenario file (.json / .gtsp)", icon=viser.Icon.FILE_UPLOAD
        )
        self.load_sensors = gui.add_upload_button("Load sensors (CSV / GeoJSON)", icon=viser.Icon.FILE_UPLOAD)
        gui.add_markdown(
            "Sensor files without clusters are grouped by k-means into K clusters. "
            f"Files up to {self.app.config.max_upload_bytes // 1_000_000} MB."
        )
        self.scenario_message = gui.add_markdown(f"Scenario: **{self.app.settings.scenario.name}**")

    def _mission_controls(self) -> None:
        gui = self.gui
        self.export_format = gui.add_dropdown("Export format", ("geojson", "csv", "plan"))
        self.export_plan = gui.add_button("Export plan (best route)", icon=viser.Icon.DOWNLOAD)
        gui.add_markdown(
            "GeoJSON / waypoint CSV work for every scenario; a QGroundControl .plan needs a "
            "geo-referenced one (sensors loaded with lat/lon)."
        )
        self.export_message = gui.add_markdown("")

    def _runs_controls(self) -> None:
        gui = self.gui
        self._runs: dict[str, RunInfo] = {}
        self._runs_lock = threading.RLock()  # setting the options runs _enable_resume
        root = self.app.config.runs_root
        self.runs_table = gui.add_markdown(
            "No runs recorded yet." if root is not None else "Recording is off (`--no-record`)."
        )
        self.run_choice = gui.add_dropdown("Run", (NO_RUNS,))
        self.resume_selected = gui.add_button("Resume selected", icon=viser.Icon.PLAYER_PLAY, disabled=True)
        self.refresh_runs_button = gui.add_button("Refresh", icon=viser.Icon.REFRESH)
        gui.add_markdown(
            f"Every game is recorded under `{root}`; a stopped, failed or interrupted run resumes from "
            "its last checkpoint (the current game stops)."
            if root is not None
            else "Start `run_dashboard.py` without `--no-record` to record runs and resume them."
        )
        self.runs_message = gui.add_markdown("")

    def _view_controls(self) -> None:
        gui = self.gui
        v = self.app.view
        self.show_game = gui.add_checkbox("Game route", v.show_game_route)
        self.show_central = gui.add_checkbox("Central-sink route (baseline)", v.show_central_route)
        self.show_hulls = gui.add_checkbox("Cluster outlines", v.show_hulls)
        self.show_labels = gui.add_checkbox("Cluster labels", v.show_labels)
        self.show_uav = gui.add_checkbox("UAV model", v.show_uav)
        self.route_shown = gui.add_dropdown("Route drawn", ("current", "best"), initial_value=v.route)
        self.animation_speed = gui.add_slider(
            "UAV animation (× real speed)", min=1.0, max=1000.0, step=1.0, initial_value=v.animation_speed
        )
        self.exaggeration = gui.add_slider(
            "Height exaggeration ×", min=1.0, max=10.0, step=0.5, initial_value=v.vertical_exaggeration
        )
        gui.add_markdown(LEGEND)

    # ------------------------------------------------------------------ reporting

    def report(self, target: Any, message: str, event: Any = None, error: bool = True) -> None:
        """Show ``message`` in ``target`` (a markdown line) and notify the browser that caused it."""
        target.content = ("⚠️ " if error else "") + message
        client = getattr(event, "client", None) if event is not None else None
        if client is not None and error:
            try:
                client.add_notification("Not applied", message, color="red", auto_close_seconds=8.0)
            except Exception:  # a client that just closed its tab
                pass

    def _guarded(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """Skip a callback that fires because another callback set this element (slider <-> field)."""

        def wrapper(event: Any) -> None:
            if getattr(self._local, "syncing", False):
                return
            fn(event)

        return wrapper

    def _set_quietly(self, handle: Any, value: Any) -> None:
        """Set an element's value without running its callbacks' effects (they see ``syncing``)."""
        self._local.syncing = True
        try:
            handle.value = value
        finally:
            self._local.syncing = False

    # ------------------------------------------------------------------ callbacks

    def _wire(self) -> None:
        app = self.app
        self.start.on_click(lambda e: app.start())
        self.pause.on_click(lambda e: app.post(Pause()))
        self.resume.on_click(lambda e: app.resume())
        self.step_round.on_click(lambda e: app.post(StepRound()))
        self.reset.on_click(self._on_reset)
        self.algo.on_update(self._guarded(self._on_algo))
        for handle in (self.seed, self.nop_epochs, self.rounds, self.local_search, self.play_on):
            handle.on_update(self._guarded(self._on_run_settings))
        for partner in ("CHP", "NOP"):
            slider, number = self.lr[partner]
            slider.on_update(self._guarded(lambda e, p=partner: self._on_lr_slider(p, e)))
            number.on_update(self._guarded(lambda e, p=partner: self._on_lr_number(p, e)))
            self.eps_growth[partner].on_update(self._guarded(lambda e, p=partner: self._on_eps(p, e)))
            for name, table in (
                ("gamma", self.gamma),
                ("batch_size", self.batch),
                ("target_update_interval", self.target_interval),
            ):
                table[partner].on_update(
                    self._guarded(lambda e, p=partner, n=name: self._on_agent_param(p, n, e))
                )
        for handle in self.uav.values():
            handle.on_update(self._guarded(self._on_uav))
        self.height.on_update(self._guarded(self._on_height))
        self.new_scenario.on_click(self._on_new_scenario)
        self.load_scenario.on_upload(self._on_load_scenario)
        self.load_sensors.on_upload(self._on_load_sensors)
        self.export_plan.on_click(self._on_export)
        self.refresh_runs_button.on_click(lambda e: self.refresh_runs(app.runs()))
        self.run_choice.on_update(lambda e: self._enable_resume())
        self.resume_selected.on_click(self._on_resume_selected)
        self.show_routes.on_click(self._on_show_routes)
        for handle, field in (
            (self.show_game, "show_game_route"),
            (self.show_central, "show_central_route"),
            (self.show_hulls, "show_hulls"),
            (self.show_labels, "show_labels"),
            (self.show_uav, "show_uav"),
            (self.route_shown, "route"),
            (self.animation_speed, "animation_speed"),
            (self.exaggeration, "vertical_exaggeration"),
        ):
            handle.on_update(lambda e, f=field: app.set_view(**{f: e.target.value}))

    def _on_reset(self, event: Any) -> None:
        try:
            self._run_settings_from_fields()
        except ValueError as e:
            self.report(self.run_message, str(e), event)
            return
        self.run_message.content = ""
        self.app.reset()

    def _run_settings_from_fields(self) -> None:
        seed = _as_int(self.seed.value, "seed")
        if seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed}")
        game = dataclasses.replace(
            self.app.settings.game,
            nop_epochs=_as_int(self.nop_epochs.value, "nop_epochs"),
            rounds=_as_int(self.rounds.value, "rounds"),
            local_search=bool(self.local_search.value),
            restart_at_equilibrium=bool(self.play_on.value),
        )  # validates
        self.app.update_settings(seed=seed, game=game)

    def _on_run_settings(self, event: Any) -> None:
        try:
            self._run_settings_from_fields()
        except ValueError as e:
            self.report(self.run_message, str(e), event)
            return
        self.run_message.content = "Applies on Reset."

    def _on_algo(self, event: Any) -> None:
        label = event.target.value
        algo = next(a for a in DASHBOARD_ALGORITHMS if ALGORITHM_LABELS[a] == label)
        dueling = algo == "gf-dueling"
        # Table 1's values for the new algorithm (the NOP's LR differs); they take effect on Reset.
        chp, nop = chp_defaults(dueling), nop_defaults(dueling)
        old = self.app.settings
        chp = _carry_agent(old.chp, chp)
        nop = dataclasses.replace(_carry_agent(old.nop, nop), learning_rate=nop.learning_rate)
        self.app.update_settings(algo=algo, chp=chp, nop=nop)
        slider, number = self.lr["NOP"]
        self._set_quietly(number, float(nop.learning_rate))
        self._set_quietly(slider, round(math.log10(nop.learning_rate), 2))
        self.run_message.content = (
            f"{label}: applies on Reset (LR_NOP set to Table 1's {format_rate(nop.learning_rate)})."
        )

    def _apply_lr(self, partner: str, value: float, event: Any) -> bool:
        try:
            params = dataclasses.replace(
                self._agent_settings(partner), learning_rate=float(value)
            )  # validates
            if not (1e-6 <= params.learning_rate <= 1.0):
                raise ValueError(f"learning_rate must be in [1e-06, 1], got {value!r}")
        except (ValueError, TypeError) as e:
            self.report(self.learning_message, str(e), event)
            return False
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetLearningRate(partner, params.learning_rate))
        self.learning_message.content = f"LR_{partner} = {format_rate(params.learning_rate)} applied."
        return True

    def _on_lr_slider(self, partner: str, event: Any) -> None:
        value = float(f"{10.0 ** float(event.target.value):.2g}")
        if self._apply_lr(partner, value, event):
            self._set_quietly(self.lr[partner][1], value)

    def _on_lr_number(self, partner: str, event: Any) -> None:
        value = float(event.target.value)
        if self._apply_lr(partner, value, event) and value > 0:
            self._set_quietly(
                self.lr[partner][0], float(np.clip(round(math.log10(value), 2), LR_LOG_MIN, LR_LOG_MAX))
            )

    def _agent_settings(self, partner: str) -> AgentParams:
        s = self.app.settings
        current = s.chp if partner == "CHP" else s.nop
        if current is None:
            dueling = s.algo == "gf-dueling"
            current = chp_defaults(dueling) if partner == "CHP" else nop_defaults(dueling)
        return current

    def _on_eps(self, partner: str, event: Any) -> None:
        try:
            params = dataclasses.replace(
                self._agent_settings(partner), epsilon_growth=float(event.target.value)
            )
        except (ValueError, TypeError) as e:
            self.report(self.learning_message, str(e), event)
            return
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetEpsilonGrowth(partner, params.epsilon_growth))
        self.learning_message.content = f"ε decay {partner} = {params.epsilon_growth:g} applied."

    def _on_agent_param(self, partner: str, name: str, event: Any) -> None:
        try:
            value = float(event.target.value) if name == "gamma" else _as_int(event.target.value, name)
            params = dataclasses.replace(self._agent_settings(partner), **{name: value})
        except (ValueError, TypeError) as e:
            self.report(self.learning_message, str(e), event)
            return
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetAgentParam(partner, name, value))
        self.learning_message.content = f"{name} {partner} = {value:g} applied."

    def uav_from_fields(self) -> UavParams:
        """The UavParams the UAV tab describes (raises ValueError naming the bad field)."""
        values: dict[str, Any] = {}
        for name, scale in self._uav_fields:
            raw = self.uav[name].value
            values[name] = _as_int(raw, name) if name == "num_propellers" else float(raw) * scale
        return dataclasses.replace(self.app.settings.uav, **values)

    def _on_uav(self, event: Any) -> None:
        try:
            uav = self.uav_from_fields()
        except (ValueError, TypeError) as e:
            self.report(self.uav_message, str(e), event)
            return
        self.app.update_settings(uav=uav)
        self.app.post(SetUavParams(uav))
        self.uav_message.content = "UAV updated: every energy shown is recomputed."

    def _on_height(self, event: Any) -> None:
        h = event.target.value
        if not (isinstance(h, (int, float)) and math.isfinite(h) and 0 <= h <= 10_000):
            self.report(self.uav_message, f"flight_height_m must be a number in [0, 10000], got {h!r}", event)
            return
        self.app.set_flight_height(float(h))
        self.uav_message.content = f"Flight height h = {float(h):g} m."

    def scenario_params_from_fields(self) -> ScenarioParams:
        """The ScenarioParams the Scenario tab describes (raises ValueError naming the bad field)."""
        f = self.scenario_fields
        return ScenarioParams(
            num_sensors=_as_int(f["num_sensors"].value, "num_sensors"),
            num_clusters=_as_int(f["num_clusters"].value, "num_clusters"),
            width_m=float(f["width_m"].value),
            depth_m=float(f["depth_m"].value),
            cluster_spread_m=float(f["cluster_spread_m"].value),
            flight_height_m=float(self.app.settings.scenario.flight_height_m),
        )

    def _on_new_scenario(self, event: Any) -> None:
        try:
            params = self.scenario_params_from_fields()
            seed = _as_int(self.scenario_seed.value, "scenario seed")
            if seed < 0:
                raise ValueError(f"scenario seed must be an integer >= 0, got {seed}")
        except (ValueError, TypeError) as e:
            self.report(self.scenario_message, str(e), event)
            return
        scenario = self.app.new_scenario(params, seed)
        self.scenario_message.content = f"Scenario: **{scenario.name}** (training reset)"

    def _upload(self, event: Any, target: Any) -> tuple[str, bytes] | None:
        file = event.target.value
        limit = self.app.config.max_upload_bytes
        if len(file.content) > limit:
            self.report(
                target,
                f"{file.name}: {len(file.content) / 1e6:.1f} MB is over the {limit / 1e6:g} MB limit",
                event,
            )
            return None
        return file.name, file.content

    def _on_load_scenario(self, event: Any) -> None:
        upload = self._upload(event, self.scenario_message)
        if upload is None:
            return
        try:
            scenario = self.app.load_scenario_bytes(*upload)
        except ValueError as e:
            self.report(self.scenario_message, str(e), event)
            return
        self.scenario_message.content = (
            f"Scenario: **{scenario.name}** ({scenario.num_sensors} sensors, "
            f"{scenario.num_clusters} clusters; training reset)"
        )

    def _on_load_sensors(self, event: Any) -> None:
        upload = self._upload(event, self.scenario_message)
        if upload is None:
            return
        try:
            k = _as_int(self.scenario_fields["num_clusters"].value, "num_clusters")
            seed = _as_int(self.scenario_seed.value, "scenario seed")
            scenario = self.app.load_sensors_bytes(*upload, num_clusters=k, seed=seed)
        except (ValueError, ImportError) as e:
            self.report(self.scenario_message, str(e), event)
            return
        self.scenario_message.content = (
            f"Sensors: **{scenario.name}** ({scenario.num_sensors} sensors, "
            f"{scenario.num_clusters} clusters; training reset)"
        )

    def _on_export(self, event: Any) -> None:
        fmt = self.export_format.value
        try:
            filename, data = self.app.export_plan(fmt)
        except (ValueError, ImportError) as e:
            self.report(self.export_message, str(e), event)
            return
        client = getattr(event, "client", None)
        if client is not None:
            client.send_file_download(filename, data, save_immediately=True)
        else:
            self.server.send_file_download(filename, data, save_immediately=True)
        self.export_message.content = f"Exported **{filename}** ({len(data):,} bytes)."

    def _on_resume_selected(self, event: Any) -> None:
        with self._runs_lock:
            info = self._runs.get(self.run_choice.value)
        if info is None:
            self.report(self.runs_message, "no run selected", event)
            return
        try:
            self.app.resume_run(info.path)
        except (ValueError, OSError) as e:
            self.report(self.runs_message, str(e), event)
            return
        self.runs_message.content = f"Resuming **{info.name}** from epoch {info.checkpoint_epoch}."

    def _enable_resume(self) -> None:
        with self._runs_lock:
            info = self._runs.get(self.run_choice.value)
        disabled = info is None or not info.resumable
        if self.resume_selected.disabled != disabled:
            self.resume_selected.disabled = disabled

    def _on_show_routes(self, event: Any) -> None:
        choice = event.target.value
        game, central = {"Game": (True, False), "Central": (False, True), "Both": (True, True)}[choice]
        self._set_quietly(self.show_game, game)
        self._set_quietly(self.show_central, central)
        self.app.set_view(show_game_route=game, show_central_route=central)

    # ------------------------------------------------------------------ drawing-loop side

    def sync_height(self, height_m: float) -> None:
        """Show the game's flight height (a loaded scenario brings its own)."""
        if abs(float(self.height.value) - height_m) > 1e-9:
            self._set_quietly(self.height, float(height_m))

    def refresh_status(self, snapshot: Snapshot | None, build_error: str | None) -> None:
        text = status_markdown(snapshot, build_error)
        if text != self.status.content:
            self.status.content = text

    def refresh_comparison(
        self, snapshot: Snapshot | None, baseline: CentralBaseline | None, baseline_error: str | None
    ) -> None:
        text = comparison_markdown(snapshot, baseline, baseline_error)
        if text != self.comparison.content:
            self.comparison.content = text

    def refresh_runs(self, runs: list[RunInfo]) -> None:
        """Show ``runs`` (``list_runs``) in the table and the dropdown; keep the selection if it is listed."""
        with self._runs_lock:
            self._runs = {r.name: r for r in runs}
            text = runs_markdown(runs)
            if text != self.runs_table.content:
                self.runs_table.content = text
            options = tuple(self._runs) or (NO_RUNS,)
            if options != tuple(self.run_choice.options):
                self.run_choice.options = options
        self._enable_resume()

    def show_settings(self, settings: GameSettings) -> None:
        """Show a game's run settings (a resumed run brings its own) in the Run tab."""
        if settings.algo in DASHBOARD_ALGORITHMS:
            self._set_quietly(self.algo, ALGORITHM_LABELS[settings.algo])
        self._set_quietly(self.seed, int(settings.seed))
        self._set_quietly(self.nop_epochs, int(settings.game.nop_epochs))
        self._set_quietly(self.rounds, int(settings.game.rounds))

    def refresh_charts(self, snapshot: Snapshot | None, baseline_energy_j: float | None) -> None:
        self.energy_chart.figure = energy_figure(snapshot, baseline_energy_j)
        self.utility_chart.figure = utility_figure(snapshot)


def _as_int(value: Any, name: str) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or float(value) != int(value)
    ):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


def _carry_agent(old: AgentParams | None, new: AgentParams) -> AgentParams:
    """Table 1's ``new`` with the person's own gamma, batch, interval, LR and epsilon from ``old``."""
    if old is None:
        return new
    return dataclasses.replace(
        new,
        learning_rate=old.learning_rate,
        gamma=old.gamma,
        batch_size=old.batch_size,
        target_update_interval=old.target_update_interval,
        epsilon_growth=old.epsilon_growth,
    )
