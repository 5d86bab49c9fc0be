"""The Scenario tab: generate a deployment, or load a scenario file or sensor positions."""

from __future__ import annotations

import viser

from core.model.params import ScenarioParams
from dashboard.panel.controller import Controller, PanelConfig
from dashboard.panel.run_tab import as_int
from dashboard.panel.widgets import Feedback


class ScenarioTab:
    """A new scenario or an upload replaces the deployment and resets training."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback, config: PanelConfig) -> None:
        self.app, self.feedback, self.config = app, feedback, config
        p = ScenarioParams()
        self.fields: dict[str, viser.GuiNumberHandle[int] | viser.GuiNumberHandle[float]] = {
            "num_sensors": gui.add_number("Sensors", p.num_sensors, step=1),
            "num_clusters": gui.add_number("Clusters K", p.num_clusters, step=1),
            "width_m": gui.add_number("Area width (m)", p.width_m, step=10.0),
            "depth_m": gui.add_number("Area depth (m)", p.depth_m, step=10.0),
            "cluster_spread_m": gui.add_number("Cluster spread σ (m)", p.cluster_spread_m, step=1.0),
        }
        self.seed: viser.GuiNumberHandle[int] = gui.add_number(
            "Scenario seed", int(config.scenario_seed), step=1
        )
        self.new_scenario: viser.GuiButtonHandle = gui.add_button("New scenario", icon=viser.Icon.MAP_PIN)
        self.new_scenario.on_click(self._on_new_scenario)
        gui.add_markdown("New scenario rebuilds the deployment and resets training.")
        self.load_scenario: viser.GuiUploadButtonHandle = gui.add_upload_button(
            "Load scenario file (.json / .gtsp)", icon=viser.Icon.FILE_UPLOAD
        )
        self.load_scenario.on_upload(self._on_load_scenario)
        self.load_sensors: viser.GuiUploadButtonHandle = gui.add_upload_button(
            "Load sensors (CSV / GeoJSON)", icon=viser.Icon.FILE_UPLOAD
        )
        self.load_sensors.on_upload(self._on_load_sensors)
        gui.add_markdown(
            "Sensor files without clusters are grouped by k-means into K clusters. "
            f"Files up to {config.max_upload_bytes // 1_000_000} MB."
        )
        self.message: viser.GuiMarkdownHandle = gui.add_markdown(
            f"Scenario: **{app.settings.scenario.name}**"
        )

    def params_from_fields(self) -> ScenarioParams:
        """The ScenarioParams the Scenario tab describes (raises ValueError naming the bad field)."""
        f = self.fields
        return ScenarioParams(
            num_sensors=as_int(f["num_sensors"].value, "num_sensors"),
            num_clusters=as_int(f["num_clusters"].value, "num_clusters"),
            width_m=float(f["width_m"].value),
            depth_m=float(f["depth_m"].value),
            cluster_spread_m=float(f["cluster_spread_m"].value),
            flight_height_m=float(self.app.settings.scenario.flight_height_m),
        )

    def _seed(self) -> int:
        seed = as_int(self.seed.value, "scenario seed")
        if seed < 0:
            raise ValueError(f"scenario seed must be an integer >= 0, got {seed}")
        return seed

    def _on_new_scenario(self, event: viser.GuiEvent) -> None:
        try:
            params = self.params_from_fields()
            seed = self._seed()
        except (ValueError, TypeError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        scenario = self.app.new_scenario(params, seed)
        self.message.content = f"Scenario: **{scenario.name}** (training reset)"

    def _upload(self, event: viser.GuiEvent) -> tuple[str, bytes] | None:
        file = event.target.value
        limit = self.config.max_upload_bytes
        if len(file.content) > limit:
            self.feedback.report(
                self.message,
                f"{file.name}: {len(file.content) / 1e6:.1f} MB is over the {limit / 1e6:g} MB limit",
                event,
            )
            return None
        return file.name, file.content

    def _on_load_scenario(self, event: viser.GuiEvent) -> None:
        upload = self._upload(event)
        if upload is None:
            return
        try:
            scenario = self.app.load_scenario_bytes(*upload)
        except ValueError as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.message.content = (
            f"Scenario: **{scenario.name}** ({scenario.num_sensors} sensors, "
            f"{scenario.num_clusters} clusters; training reset)"
        )

    def _on_load_sensors(self, event: viser.GuiEvent) -> None:
        upload = self._upload(event)
        if upload is None:
            return
        try:
            k = as_int(self.fields["num_clusters"].value, "num_clusters")
            seed = as_int(self.seed.value, "scenario seed")
            scenario = self.app.load_sensors_bytes(*upload, num_clusters=k, seed=seed)
        except (ValueError, ImportError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.message.content = (
            f"Sensors: **{scenario.name}** ({scenario.num_sensors} sensors, "
            f"{scenario.num_clusters} clusters; training reset)"
        )
