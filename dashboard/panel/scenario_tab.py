"""The Scenario tab: generate a deployment, or load a scenario file or sensor positions."""

from __future__ import annotations

import viser

from core.model.params import ScenarioParams
from dashboard.panel.controller import Controller, PanelConfig
from dashboard.panel.fields import FieldGroup, TypedField
from dashboard.panel.widgets import Feedback
from dashboard.typed import in_labels, show_number


class ScenarioTab:
    """A new scenario or an upload replaces the deployment and resets training."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback, config: PanelConfig) -> None:
        self.app, self.feedback, self.config = app, feedback, config
        p = ScenarioParams()
        self.group = FieldGroup(feedback, commit_hint="New scenario uses them")
        self.fields: dict[str, TypedField] = {}
        for name, label, value, integer in (
            ("num_sensors", "Sensors", p.num_sensors, True),
            ("num_clusters", "Clusters K", p.num_clusters, True),
            ("width_m", "Area width (m)", p.width_m, False),
            ("depth_m", "Area depth (m)", p.depth_m, False),
            ("cluster_spread_m", "Cluster spread σ (m)", p.cluster_spread_m, False),
        ):
            self.fields[name] = self.group.add(
                gui, name, label, value, lambda v, t=label: f"{t} = {show_number(v)}", integer=integer
            )
        self.seed: TypedField[int] = self.group.add(
            gui, "seed", "Scenario seed", int(config.scenario_seed), self._check_seed, integer=True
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
        """The ScenarioParams the Scenario tab's fields describe (raises ValueError naming the bad field)."""
        f = self.fields
        return ScenarioParams(
            num_sensors=f["num_sensors"].value,
            num_clusters=f["num_clusters"].value,
            width_m=float(f["width_m"].value),
            depth_m=float(f["depth_m"].value),
            cluster_spread_m=float(f["cluster_spread_m"].value),
            flight_height_m=float(self.app.settings.scenario.flight_height_m),
        )

    @staticmethod
    def _check_seed(seed: int) -> str:
        if seed < 0:
            raise ValueError(f"Scenario seed must be an integer >= 0, got {seed}")
        return f"Scenario seed = {seed}"

    def _on_new_scenario(self, event: viser.GuiEvent) -> None:
        before = {name: field.value for name, field in self.group.fields.items()}
        if not self.group.commit(list(self.group.fields.values()), event):
            return
        try:
            params = self.params_from_fields()
        except (ValueError, TypeError) as e:  # the values together are refused: back to those in force
            for name, field in self.group.fields.items():
                if field.value != before[name]:
                    field.show(before[name])
            self.feedback.report(self.message, in_labels(str(e), self.group.labels), event)
            return
        scenario = self.app.new_scenario(params, self.seed.value)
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
        if upload is None or not self.group.commit([self.fields["num_clusters"], self.seed], event):
            return
        try:
            scenario = self.app.load_sensors_bytes(
                *upload, num_clusters=self.fields["num_clusters"].value, seed=self.seed.value
            )
        except ValueError as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.message.content = (
            f"Sensors: **{scenario.name}** ({scenario.num_sensors} sensors, "
            f"{scenario.num_clusters} clusters; training reset)"
        )
