"""The dashboard in a wind and around no-fly zones, in a real browser: a wind typed key by key in the UAV tab
reaches the game, the scene's arrow points where the air goes, the status keeps the ground distance while
the energy changes, a wind the UAV cannot fly in is refused in one line; a dashboard started with a no-fly
GeoJSON draws the zone's prism and a route that keeps out of it, and the Mission tab gives the way home."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from core.model.nofly import NoFlyZones
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from core.model.wind import Wind
from dashboard import scene_paths as paths
from dashboard.cli import build_parser, flown_scenario
from dashboard.panel.uav_tab import WIND_FROM_LABEL, WIND_SPEED_LABEL
from dashboard.texts import format_energy, format_length
from tests.helpers import (
    VISIBLE,
    close_notifications,
    dashboard_page,
    eventually,
    one_torch_thread,
    says,
    shows,
    small_dashboard,
    type_into,
)

pytestmark = pytest.mark.browser

BIG_BATTERY = UavParams(battery_wh=1000.0)
"""One flight whatever the order: the distance flown is the tour's, the same in every wind."""
WALL = np.array([[3400.0, -100.0], [3600.0, -100.0], [3600.0, 1500.0], [3400.0, 1500.0]])


def shots(tmp_path: Path) -> Path:
    """Where the screenshots go (``DASHBOARD_SHOTS`` to keep them)."""
    out = Path(os.environ.get("DASHBOARD_SHOTS", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    return out


def visible(page, name: str):
    return page.evaluate(VISIBLE, name)


def test_a_typed_wind_reaches_the_game_turns_the_arrow_and_keeps_the_ground_distance(browser, tmp_path):
    with (
        one_torch_thread(),
        small_dashboard(uav=BIG_BATTERY) as app,
        dashboard_page(browser, app.url) as page,
    ):
        close_notifications(page)
        eventually(lambda: visible(page, paths.WIND_ARROW) is False, timeout=30)  # still air: hidden
        still = app.latest
        flown = format_length(still.scenario.ground_flight_length(still.best_heads, still.best_order))
        eventually(lambda: f"{flown} flown" in app.panel.status.content)
        page.get_by_role("tab", name="UAV", exact=True).click()
        type_into(page, WIND_SPEED_LABEL, "8")
        says(page, lambda: app.panel.uav.message.content, "Wind 8 m/s from 0° applied")
        type_into(page, WIND_FROM_LABEL, "270")
        says(page, lambda: app.panel.uav.message.content, "Wind 8 m/s from 270° applied")
        eventually(lambda: app.latest.scenario.wind == Wind(8.0, 270.0), timeout=20)
        assert app.settings.scenario.wind == Wind(8.0, 270.0)  # what Reset builds keeps it
        windy = app.latest
        assert windy.best_energy_j != pytest.approx(still.best_energy_j)  # priced at the airspeeds
        # The arrow is in the page's scene and points east (the air goes away from 270°, the west).
        eventually(lambda: visible(page, paths.WIND_ARROW) is True, timeout=20)
        assert visible(page, paths.WIND_LABEL) is True

        def heading() -> float:  # the arrow's yaw, degrees from east (the drawing loop turns it next frame)
            w, _, _, z = app.scene.wind_arrow.wxyz
            return math.degrees(2 * math.atan2(z, w))

        eventually(lambda: abs(heading()) < 1e-6 and app.scene.wind_label.text == "wind 8 m/s from 270°", 20)
        page.get_by_text("wind: where the air goes").first.wait_for(timeout=20_000)  # the legend's line
        # The status: the same ground distance, the new energy.
        energy = format_energy(float(windy.best_energy_j))
        eventually(lambda: energy in app.panel.status.content, timeout=20)
        status = app.panel.status.content
        assert f"{flown} flown" in status
        planning = windy.scenario.flight_length(windy.best_heads, windy.best_order)
        assert format_length(planning) != flown and format_length(planning) not in status
        page.get_by_text(f"{flown} flown").first.wait_for(timeout=20_000)
        page.screenshot(path=str(shots(tmp_path) / "wind-1440.png"))
        # A wind the UAV cannot fly in: refused in one line, the field and the game keep 8 m/s.
        type_into(page, WIND_SPEED_LABEL, "15")
        says(page, lambda: app.panel.uav.message.content, "Wind speed (m/s) = 15 refused")
        message = app.panel.uav.message.content
        assert "needs airspeed 25.0 m/s" in message and "v_max 20 m/s" in message
        assert "\n" not in message
        shows(page, WIND_SPEED_LABEL, "8")
        assert app.latest.scenario.wind == Wind(8.0, 270.0)
        assert app.settings.scenario.wind == Wind(8.0, 270.0)
        # Back to still air: the arrow hides again.
        type_into(page, WIND_SPEED_LABEL, "0")
        eventually(lambda: app.latest.scenario.wind is None, timeout=20)
        eventually(lambda: visible(page, paths.WIND_ARROW) is False, timeout=20)


@pytest.fixture
def zoned_app(tmp_path):
    """A dashboard started as ``run_dashboard.py --no-fly wall.geojson`` would start it."""
    from dashboard.app import DashboardApp, DashboardConfig

    wall = tmp_path / "wall.geojson"
    ring = [*WALL.tolist(), WALL[0].tolist()]
    wall.write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "wall"}, '
        f'"geometry": {{"type": "Polygon", "coordinates": [{ring}]}}}}]}}'
    )
    base = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    scenario = flown_scenario(base, build_parser("t").parse_args(["--no-fly", str(wall)]))
    with one_torch_thread():
        app = DashboardApp(
            DashboardConfig(
                port=0,
                scenario=scenario,
                autostart=False,
                baseline_time_limit_s=0.5,
                game=GameParams(nop_epochs=400, rounds=2),
                uav=BIG_BATTERY,
                uav_hz=4.0,
                show_uav=False,
            )
        )
        try:
            assert app.trainer.wait_ready(60)
            yield app
        finally:
            app.close()


def test_a_no_fly_zone_is_drawn_and_the_route_keeps_out_of_it(browser, zoned_app, tmp_path):
    app = zoned_app
    zone = NoFlyZones((WALL,), clearance_m=1.0)  # the scene's float32 points sit within 1 mm of a corner
    with dashboard_page(browser, app.url) as page:
        close_notifications(page)
        eventually(lambda: visible(page, paths.NO_FLY) is True, timeout=30)
        assert visible(page, paths.NO_FLY_OUTLINE) is True
        page.get_by_text("no-fly zone, up to flight height").first.wait_for(timeout=20_000)
        eventually(lambda: app.scene.drawn_plan is not None, timeout=30)
        snap = app.latest
        stops = snap.scenario.positions[snap.best_heads[snap.best_order]]
        straight = np.vstack([snap.scenario.base_station, stops, snap.scenario.base_station])
        assert zone.blocked(straight[:-1], straight[1:]).any()  # the straight route would cross the wall
        with app.server.atomic():  # the drawing loop updates the route inside one
            segments, _ = app.scene.route_segments
        frame = app.scene.frame
        ends = segments[:, :, :2].astype(float) * frame.units_per_scene + frame.origin
        assert not zone.blocked(ends[:, 0], ends[:, 1]).any()
        assert len(segments) > len(straight) + 1  # the climb, the legs, the descent and the corners
        page.screenshot(path=str(shots(tmp_path) / "no-fly-1440.png"))
        page.get_by_role("tab", name="Mission", exact=True).click()
        page.get_by_text("The way home").first.wait_for(timeout=20_000)
        page.get_by_text("least margin at").first.wait_for()
        page.get_by_text("Home in reach from every sink").first.wait_for()
        page.screenshot(path=str(shots(tmp_path) / "way-home-1440.png"))
    with dashboard_page(browser, app.url, size=(1280, 720)) as small:
        close_notifications(small)
        eventually(lambda: visible(small, paths.NO_FLY) is True, timeout=30)
        small.get_by_text("no-fly zone, up to flight height").first.wait_for(timeout=20_000)
        small.screenshot(path=str(shots(tmp_path) / "no-fly-1280.png"))
