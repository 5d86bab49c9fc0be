"""The View tab's "This tab's view" of one browser tab: which layers it draws, the route drawn, the UAV's
animation and the height exaggeration, and "Restore view defaults".

The settings are this tab's alone (other tabs keep theirs). The other sub-tabs that hold a view setting
(the scene choice, the per-cluster sort) change it through ``set_option`` and put their own widget back in
``on_restore``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import viser

from dashboard.tab_texts import ROUTE_CHOICES
from dashboard.view_options import ViewOptions


class ViewSettings:
    """The tab's view settings (``options``) and the widgets that change them (in ``client.gui``).

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared View tab (first in it).
        defaults: a new tab's settings, and what "Restore view defaults" goes back to.
    """

    def __init__(self, gui: viser.GuiApi, defaults: Callable[[], ViewOptions]) -> None:
        self._defaults = defaults
        self.options = defaults()
        """Replaced as a whole by the callbacks (viser's thread pool); read by the drawing loop."""
        self.on_restore: list[Callable[[], None]] = []
        """Called after "Restore view defaults" put ``options`` back: other sub-tabs show them."""
        self._fields: list[tuple[viser.GuiInputHandle, str]] = []
        """Each checkbox and slider, and the setting it shows."""
        gui.add_markdown("**This tab's view** (other tabs keep their own):", order=-60.0)
        self.game_route = self._add_checkbox(gui, "Game route", "show_game_route", -59.0)
        self.central_route = self._add_checkbox(gui, "Central-sink route", "show_central_route", -58.0)
        self.hulls = self._add_checkbox(gui, "Cluster outlines", "show_hulls", -57.0)
        self.labels = self._add_checkbox(gui, "Cluster labels", "show_labels", -56.0)
        self.legend = self._add_checkbox(
            gui,
            "Legend over the scene",
            "show_legend",
            -55.5,
            hint="What each glyph and line is, under the headline (this tab only).",
        )
        self.uav = self._add_checkbox(gui, "UAV model", "show_uav", -55.0)
        self.fly = self._add_checkbox(
            gui,
            "Fly the UAV along the route",
            "fly_uav",
            -54.9,
            hint="Unticked, the model waits above the base, where the route starts. A flying model makes "
            "this page redraw all the time: free with a GPU, about a CPU core in a browser without one.",
        )
        self.chp_preference = self._add_checkbox(
            gui,
            "Colour candidate sinks by the CHP's preference",
            "chp_preference",
            -54.86,
            hint="Each sensor that may be its cluster's sink, coloured by the CHP's Q-value for choosing it "
            "in its present state, from dark purple (least preferred in its cluster) to yellow (most). It "
            "moves as the CHP learns (this tab only).",
        )
        self.route_drawn: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Route drawn (this tab)", tuple(ROUTE_CHOICES), initial_value="best route so far", order=-54.8
        )
        self.route_drawn.on_update(lambda e: self.set_option(e, route=ROUTE_CHOICES[str(e.target.value)]))
        self.animation = self._add_slider(
            gui, "UAV animation (× real speed)", "animation_speed", 1000.0, 1.0, -54.6
        )
        self.exaggeration = self._add_slider(
            gui, "Height exaggeration ×", "vertical_exaggeration", 10.0, 0.5, -54.4
        )
        self.restore: viser.GuiButtonHandle = gui.add_button(
            "Restore view defaults", icon=viser.Icon.REFRESH, order=-54.0
        )
        self.restore.on_click(lambda e: self.restore_defaults())

    def _add_checkbox(
        self, gui: viser.GuiApi, label: str, name: str, order: float, hint: str | None = None
    ) -> viser.GuiCheckboxHandle:
        """A checkbox for the boolean setting ``name``."""
        handle = gui.add_checkbox(label, getattr(self.options, name), hint=hint, order=order)
        handle.on_update(lambda e: self.set_option(e, **{name: bool(e.target.value)}))
        self._fields.append((handle, name))
        return handle

    def _add_slider(
        self, gui: viser.GuiApi, label: str, name: str, most: float, step: float, order: float
    ) -> viser.GuiSliderHandle[float]:
        """A slider from 1 to ``most`` for the setting ``name``."""
        value = getattr(self.options, name)
        handle = gui.add_slider(label, min=1.0, max=most, step=step, initial_value=value, order=order)
        handle.on_update(lambda e: self.set_option(e, **{name: float(e.target.value)}))
        self._fields.append((handle, name))
        return handle

    # ------------------------------------------------------------------ callbacks (viser's thread pool)

    # A value the server sets itself (``handle.value = ...``) runs the callbacks at once with no client:
    # they ignore it, so only what the person changes counts.

    def set_option(self, event: viser.GuiEvent, **changes: object) -> None:
        """The person changed a setting (a value the server set is ignored)."""
        if event.client is None:
            return
        self.options = dataclasses.replace(self.options, **changes)

    def show_routes(self, game: bool, central: bool) -> None:
        """Draw the game's route, the central-sink route or both (the boxes show the choice)."""
        self.game_route.value, self.central_route.value = game, central
        self.options = dataclasses.replace(self.options, show_game_route=game, show_central_route=central)

    def restore_defaults(self) -> None:
        """Back to a new tab's settings, in every widget that shows one."""
        self.options = self._defaults()
        for handle, name in self._fields:
            handle.value = getattr(self.options, name)
        self.route_drawn.value = "best route so far"
        for restore in self.on_restore:
            restore()
