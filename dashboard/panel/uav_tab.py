"""The UAV tab: the energy model's parameters (section 3) and the flight height h."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import viser

from core.game.events import SetUavParams
from core.model.params import UavParams
from dashboard.panel.controller import Controller
from dashboard.panel.run_tab import as_int
from dashboard.panel.widgets import Feedback

MEGA = 1e6
UAV_FIELDS: tuple[tuple[str, str, float, float], ...] = (
    # (field, label, scale shown/stored, step); values are shown in the label's unit.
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
)


class UavTab:
    """One number per UavParams field (every energy shown is recomputed on a change) and the height."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback) -> None:
        self.app, self.feedback = app, feedback
        uav = app.settings.uav
        self.fields: dict[str, viser.GuiNumberHandle[Any]] = {}
        for name, label, scale, step in UAV_FIELDS:
            value = getattr(uav, name) / scale
            initial = int(value) if name == "num_propellers" else float(value)
            self.fields[name] = gui.add_number(label, initial, step=step)
            self.fields[name].on_update(feedback.guarded(self._on_uav))
        self.height: viser.GuiNumberHandle[float] = gui.add_number(
            "Flight height h (m)", float(app.settings.scenario.flight_height_m), step=1.0
        )
        self.height.on_update(feedback.guarded(self._on_height))
        self.message: viser.GuiMarkdownHandle = gui.add_markdown("")

    def uav_from_fields(self) -> UavParams:
        """The UavParams the UAV tab describes (raises ValueError naming the bad field)."""
        values: dict[str, Any] = {}
        for name, _label, scale, _step in UAV_FIELDS:
            raw = self.fields[name].value
            values[name] = as_int(raw, name) if name == "num_propellers" else float(raw) * scale
        return dataclasses.replace(self.app.settings.uav, **values)

    def _on_uav(self, event: viser.GuiEvent) -> None:
        try:
            uav = self.uav_from_fields()
        except (ValueError, TypeError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.app.update_settings(uav=uav)
        self.app.post(SetUavParams(uav))
        self.message.content = "UAV updated: every energy shown is recomputed."

    def _on_height(self, event: viser.GuiEvent) -> None:
        h = self.height.value
        if not (isinstance(h, (int, float)) and math.isfinite(h) and 0 <= h <= 10_000):
            self.feedback.report(
                self.message, f"flight_height_m must be a number in [0, 10000], got {h!r}", event
            )
            return
        self.app.set_flight_height(float(h))
        self.message.content = f"Flight height h = {float(h):g} m."

    def sync_height(self, height_m: float) -> None:
        """Show the game's flight height (a loaded scenario brings its own)."""
        if abs(float(self.height.value) - height_m) > 1e-9:
            self.feedback.set_quietly(self.height, float(height_m))
