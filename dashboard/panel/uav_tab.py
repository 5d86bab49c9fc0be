"""The UAV tab: the energy model's parameters (section 3), the flight height h and the wind (Model note 33),
each a typed field.

A wind is checked here before it is posted (``SetWind``): one the UAV cannot fly in (a leg into it needs an
airspeed over v_max) is refused in one line, the field shows the wind in force again and nothing is posted;
a UAV change that would leave the UAV unable to fly in the wind in force is refused the same way.
"""

from __future__ import annotations

import dataclasses
import math

import viser

from core.game.events import SetUavParams, SetWind
from core.model.params import UavParams
from core.model.wind import Wind, WindError, in_wind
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
WIND_SPEED_LABEL = "Wind speed (m/s)"
WIND_FROM_LABEL = "Wind from (° from north)"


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
        wind = app.settings.scenario.wind
        self.wind_speed: TypedField[float] = self.group.add(
            gui,
            "wind_speed",
            WIND_SPEED_LABEL,
            0.0 if wind is None else wind.speed_mps,
            self._apply_wind_speed,
            hint="A steady wind over the whole area (0: still air); every leg is priced at its airspeed",
            code="wind speed",
        )
        self.wind_from: TypedField[float] = self.group.add(
            gui,
            "wind_from",
            WIND_FROM_LABEL,
            0.0 if wind is None else wind.from_deg,
            self._apply_wind_from,
            hint="Where the wind blows from, clockwise from north: 0 north, 90 east, 270 west",
            code="wind direction",
        )
        self.group.add_lines(gui)
        self.defaults: viser.GuiButtonHandle = gui.add_button(
            "Restore UAV defaults", icon=viser.Icon.REFRESH, hint="Model note 3's quadrotor (h stays)"
        )
        self.defaults.on_click(lambda e: self.restore_defaults())

    def restore_defaults(self) -> None:
        """The default UAV (Model note 3), applied at once; the flight height is the scenario's and stays (so
        does the wind, unless the default UAV cannot fly in it: then nothing changes)."""
        uav = UavParams()
        try:
            self._check_wind(self.app.settings.scenario.wind, uav, "UAV defaults")
        except ValueError as e:
            self.message.content = str(e)
            return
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
        self._check_wind(
            self.app.settings.scenario.wind, uav, f"{self.fields[name].label} = {show_number(shown)}"
        )
        self.app.update_settings(uav=uav)
        self.app.post(SetUavParams(uav))
        return f"{self.fields[name].label} = {show_number(shown)} applied: every energy shown is recomputed."

    def _check_wind(self, wind: Wind | None, uav: UavParams, what: str) -> None:
        """Raise ValueError ("<what> refused: ...", one line, the labels shown) when ``uav`` cannot fly in
        ``wind``."""
        if wind is None or wind.calm:
            return
        scenario = dataclasses.replace(self.app.settings.scenario.ground, wind=wind)
        try:
            in_wind(scenario, uav)  # every leg's airspeed (cached per UAV)
        except WindError as e:
            why = str(e).replace("ground speed,", "ground speed (Speed v_UAV),")
            raise ValueError(f"{what} refused: {why.replace('maximum', 'maximum v_max')}") from None

    def _set_wind(self, speed: float, from_deg: float, any_direction: bool, what: str) -> str:
        try:
            wind = Wind(float(speed), float(from_deg), any_direction)
        except WindError as e:
            raise ValueError(str(e)) from None  # "wind speed must be ..." (the field puts its label in)
        self._check_wind(wind, self.app.settings.uav, what)
        applied = None if wind.calm else wind
        scenario = dataclasses.replace(self.app.settings.scenario, wind=applied)
        self.app.update_settings(scenario=scenario)
        self.app.post(SetWind(applied))
        if applied is None:
            return "Still air (wind 0 m/s): every energy shown is recomputed."
        return f"Wind {wind.describe()} applied: every energy shown is recomputed."

    def _apply_wind_speed(self, speed: float) -> str:
        wind = self.app.settings.scenario.wind
        from_deg = float(self.wind_from.value)
        what = f"{WIND_SPEED_LABEL} = {show_number(speed)}"
        return self._set_wind(speed, from_deg, wind is not None and wind.any_direction, what)

    def _apply_wind_from(self, from_deg: float) -> str:
        what = f"{WIND_FROM_LABEL} = {show_number(from_deg)}"
        return self._set_wind(float(self.wind_speed.value), from_deg, False, what)  # no more "any direction"

    def show_wind(self, wind: Wind | None) -> None:
        """Show the wind in force (a resumed run or a loaded scenario brings its own)."""
        speed, from_deg = (
            (0.0, float(self.wind_from.value)) if wind is None else (wind.speed_mps, wind.from_deg)
        )
        if float(self.wind_speed.value) != speed:
            self.wind_speed.show(speed)
        if wind is not None and float(self.wind_from.value) != from_deg:
            self.wind_from.show(from_deg)

    def _apply_height(self, h: float) -> str:
        if not (math.isfinite(h) and 0 <= h <= MAX_HEIGHT_M):
            raise ValueError(f"flight_height_m must be a number in [0, {MAX_HEIGHT_M:g}], got {h!r}")
        self.app.set_flight_height(float(h))
        return f"Flight height h = {float(h):g} m."

    def sync_height(self, height_m: float) -> None:
        """Show the game's flight height (a loaded scenario brings its own)."""
        if abs(float(self.height.value) - height_m) > 1e-9:
            self.height.show(float(height_m))
