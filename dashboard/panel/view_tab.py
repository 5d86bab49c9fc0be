"""The View tab: the route drawn, the UAV animation, the height exaggeration, the legend (shared by every
browser tab); which layers a browser tab shows is its own (``dashboard.tab_view`` adds those toggles)."""

from __future__ import annotations

import viser

from dashboard.panel.controller import Controller
from dashboard.texts import LEGEND


class ViewTab:
    def __init__(self, gui: viser.GuiApi, app: Controller) -> None:
        v = app.view
        self.route_shown: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Route drawn", ("current", "best"), initial_value=v.route
        )
        self.animation_speed: viser.GuiSliderHandle[float] = gui.add_slider(
            "UAV animation (× real speed)", min=1.0, max=1000.0, step=1.0, initial_value=v.animation_speed
        )
        self.exaggeration: viser.GuiSliderHandle[float] = gui.add_slider(
            "Height exaggeration ×", min=1.0, max=10.0, step=0.5, initial_value=v.vertical_exaggeration
        )
        gui.add_markdown(LEGEND)
        for handle, field in (
            (self.route_shown, "route"),
            (self.animation_speed, "animation_speed"),
            (self.exaggeration, "vertical_exaggeration"),
        ):
            handle.on_update(lambda e, f=field: app.set_view(**{f: e.target.value}))
