"""The "Pick a sink" tab of one browser tab: click sensors to make them their clusters' sinks, and see that
route (orange, in this tab alone) priced next to the game's best.

The route through the picked sinks is the core's (``core.game.compare.route_for_sinks``): the other sinks
and the visiting order are the best the local search finds around the picks.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable

import viser

from core.game.compare import Breakdown, PickedRoute, route_for_sinks
from core.game.events import Snapshot
from core.routing.objective import RouteObjective
from dashboard import scene as sb
from dashboard.scene_paths import PICK_ROUTE, PICK_SINKS
from dashboard.tab_texts import nearest_sensor, pick_markdown, toggle_pick
from dashboard.tab_view.overlays import RouteOverlay

PICK_COLOR = (245, 130, 0)


class PickASink:
    """The Pick a sink tab's widgets (in ``client.gui``), the picks and the picked route's two nodes.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared Pick a sink tab.
        client: the browser tab (its scene reports the clicks and draws the route).
        app: the dashboard (``latest``, ``scene.frame``, ``baseline``).
        on_change: called when the picks change, so that the text follows at once.
    """

    def __init__(
        self, gui: viser.GuiApi, client: viser.ClientHandle, app, on_change: Callable[[], None]
    ) -> None:
        self.client, self.app = client, app
        self._on_change = on_change
        self.picks: dict[int, int] = {}
        """{cluster index: sensor index} the person picked."""
        self.picked: PickedRoute | None = None
        """The best route found through ``picks`` (None: no picks)."""
        self.error: str | None = None
        """Why the last picks could not be applied (shown above the text)."""
        self.enabled: viser.GuiCheckboxHandle = gui.add_checkbox("Pick sinks by clicking sensors", False)
        self.release: viser.GuiButtonHandle = gui.add_button("Release all picks", icon=viser.Icon.X)
        self.text: viser.GuiMarkdownHandle = gui.add_markdown(pick_markdown(None, None, None))
        self.enabled.on_update(lambda e: self._on_enabled())
        self.release.on_click(lambda e: self.set_picks({}))
        self.overlay = RouteOverlay(client.scene, PICK_ROUTE, PICK_SINKS, PICK_COLOR, 3.0, 2.6)

    # ------------------------------------------------------------------ callbacks (viser's thread pool)

    def _on_enabled(self) -> None:
        scene = self.client.scene
        if self.enabled.value:
            scene.on_click()(self.on_scene_click)
        else:
            with contextlib.suppress(Exception):
                scene.remove_click_callback(self.on_scene_click)

    def on_scene_click(self, event: viser.ScenePointerEvent) -> None:
        """A click in the scene: the sensor under it becomes its cluster's sink (or is released)."""
        snap, frame = self.app.latest, self.app.scene.frame
        if snap is None or frame is None:
            return
        s = snap.scenario
        xy = frame.xy(sb.layout_positions(s))
        width, depth = frame.size
        lift = max(width, depth) / 160.0 * 0.45  # the sensors' sprites float this high
        node = nearest_sensor(xy, event.ray_origin, event.ray_direction, max(width, depth) / 60.0, lift)
        if node is not None:
            self.set_picks(toggle_pick(s, self.picks, node))

    def set_picks(self, picks: dict[int, int]) -> None:
        """Route through ``picks`` ({cluster index: sensor index}; empty: release them all)."""
        snap = self.app.latest
        self.picks = picks
        self.error = None
        if not picks or snap is None:
            self.picked = None
        else:
            s = snap.scenario
            baseline = self.app.baseline.result(s, snap.params.radio_range_m)
            more = (baseline.order,) if baseline is not None else ()
            try:
                self.picked = route_for_sinks(
                    s,
                    snap.uav,
                    picks,
                    snap.best_heads,
                    snap.best_order,
                    more_orders=more,
                    kicks=16 if s.num_clusters <= 30 else (4 if s.num_clusters <= 60 else 0),
                    objective=RouteObjective(s, snap.uav, snap.params),  # the game's range and sorties
                )
            except ValueError as e:
                self.picked, self.error = None, str(e)
        self.overlay.redraw()  # whatever it was, draw again
        self._on_change()

    # ------------------------------------------------------------------ drawing loop

    def release_all(self) -> None:
        """A new game: the picks belong to the old one."""
        if self.picks:
            self.set_picks({})

    def draw(self, snap: Snapshot, frame: sb.SceneFrame) -> None:
        """The picked route in ``frame``, with diamonds on the picked sinks; hidden without picks."""
        picked = self.picked
        key = None if picked is None else (id(picked), id(frame), snap.scenario.flight_height_m)
        if not self.overlay.changed(key):
            return
        if picked is None:
            self.overlay.hide()
            return
        marked = list(picked.fixed) if picked.fixed else slice(1)
        self.overlay.show(snap.scenario, frame, picked.heads, picked.order, marked)

    def refresh_text(self, snap: Snapshot, breakdown: Breakdown | None) -> None:
        """The picked route's energy (and cost) next to the game's best and the central-sink route's."""
        central_j = breakdown.central_energy_j if breakdown is not None else None
        picked = self.picked
        game_cost_j = None
        if picked is not None:  # the UAV may have changed since the pick: price it under the current one
            energy = snap.route_energy_j(picked.heads, picked.order, picked.tour_length)
            cost = energy
            if snap.params.sensor_weight > 0:  # the game minimises UAV + W x sensors: compare on that
                objective = RouteObjective(snap.scenario, snap.uav, snap.params)
                cost = objective.cost(picked.heads, picked.order, picked.tour_length)
                game_cost_j = objective.cost(snap.best_heads, snap.best_order, snap.best_tour_length)
            picked = dataclasses.replace(picked, energy_j=float(energy), cost_j=float(cost))
        text = pick_markdown(
            picked, snap.best_energy_j, snap.scenario, central_j, game_cost_j, snap.params.sensor_weight
        )
        if self.error:
            text = f"Not applied: {self.error}\n\n" + text
        if text != self.text.content:
            self.text.content = text
