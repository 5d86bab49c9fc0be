"""The UAV tab: the energy model's parameters (section 3) and the flight height h, each a typed field."""

from __future__ import annotations

import dataclasses
import math

import viser

from core.game.events import SetUavParams
from core.model.params import UavParams
from dashboard.panel.controller import Controller
from dashboard.panel.fields import FieldGroup, TypedField
from dashboard.panel.widgets import Feedback
from dashboard.typed import show_number

MEGA = 1e6
UAV_FIELDS: tuple[tuple[str, str, float], ...] = (
    # (field, label, scale shown/stored); values are shown in the label's unit.
    ("mass_kg", "Mass m (kg)", 1.0),
    ("propeller_radius_m", "Propeller radius r_p (m)", 1.0),
    ("num_propellers", "Propellers n_p", 1.0),
    ("air_density", "Air density ρ (kg/m³)", 1.0),
    ("speed_mps", "Speed v_UAV (m/s)", 1.0),
    ("max_speed_mps", "v_max (m/s)", 1.0),
    ("max_power_w", "P_max (W)", 1.0),
    ("idle_power_w", "P_idle (W)", 1.0),
    ("data_volume_bits", "Data per cluster (Mbit)", MEGA),
    ("transmission_rate_bps", "Transmission rate (Mbit/s)", MEGA),
    ("battery_wh", "Battery (Wh)", 1.0),
    ("reserve_percent", "Battery reserve (%)", 1.0),
)
MAX_HEIGHT_M = 10_000.0


class UavTab:
    """One typed field per UavParams field, each validated and applied on its own (every energy shown is
    recomputed), and the flight height."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback) -> None:
        self.app = app
        self.group = FieldGroup(feedback)
        uav = app.settings.uav
        self.fields: dict[str, TypedField] = {}
        for name, label, scale in UAV_FIELDS:
            integer = name == "num_propellers"
            value = getattr(uav, name)
            self.fields[name] = self.group.add(
                gui,
                name,
                label,
                int(value) if integer else float(value) / scale,
                lambda v, n=name, s=scale: self._apply_uav(n, v, s),
                integer=integer,
            )
        self.height: TypedField[float] = self.group.add(
            gui,
            "flight_height_m",
            "Flight height h (m)",
            float(app.settings.scenario.flight_height_m),
            self._apply_height,
        )
        self.group.add_lines(gui)
        self.defaults: viser.GuiButtonHandle = gui.add_button(
            "Restore UAV defaults", icon=viser.Icon.REFRESH, hint="Model note 3's quadrotor (h stays)"
        )
        self.defaults.on_click(lambda e: self.restore_defaults())

    def restore_defaults(self) -> None:
        """The default UAV (Model note 3), applied at once; the flight height is the scenario's and stays."""
        uav = UavParams()
        self.app.update_settings(uav=uav)
        self.app.post(SetUavParams(uav))
        for name, _, scale in UAV_FIELDS:
            value = getattr(uav, name)
            self.fields[name].show(int(value) if name == "num_propellers" else float(value) / scale)
        self.message.content = "UAV defaults restored: every energy shown is recomputed."

    @property
    def message(self) -> viser.GuiMarkdownHandle:
        assert self.group.message is not None
        return self.group.message

    def _apply_uav(self, name: str, shown: float | int, scale: float) -> str:
        value = shown if name == "num_propellers" else float(shown) * scale
        uav = dataclasses.replace(self.app.settings.uav, **{name: value})  # validates; names the field
        self.app.update_settings(uav=uav)
        self.app.post(SetUavParams(uav))
        return f"{self.fields[name].label} = {show_number(shown)} applied: every energy shown is recomputed."

    def _apply_height(self, h: float) -> str:
        if not (math.isfinite(h) and 0 <= h <= MAX_HEIGHT_M):
            raise ValueError(f"flight_height_m must be a number in [0, {MAX_HEIGHT_M:g}], got {h!r}")
        self.app.set_flight_height(float(h))
        return f"Flight height h = {float(h):g} m."

    def sync_height(self, height_m: float) -> None:
        """Show the game's flight height (a loaded scenario brings its own)."""
        if abs(float(self.height.value) - height_m) > 1e-9:
            self.height.show(float(height_m))
