"""The dashboard server without a browser: scene handles, GUI values, commands reaching the game, security.

Each test starts a real ``DashboardApp`` on a free port (port=0) with a tiny scenario and budget. GUI
elements are driven the way viser drives them: assigning ``handle.value`` runs the element's callbacks.
"""

from __future__ import annotations

import json
import re
import socket
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import msgspec
import numpy as np
import pytest

from core.model.params import UavParams
from dashboard.scene import route_segment_bound
from dashboard.texts import format_rate
from dashboard.typed import show_number
from tests.helpers import small_scenario, typed, wait_for


def best_energy_kj(app) -> float:
    match = re.search(r"Best energy: \*\*([\d,.]+) kJ", app.panel.status.content)
    assert match, app.panel.status.content
    return float(match.group(1).replace(",", ""))


def epoch_shown(app) -> int:
    match = re.search(r"Epoch: \*\*(\d+)\*\*", app.panel.status.content)
    return int(match.group(1)) if match else -1


# ---------------------------------------------------------------------------------------------- security


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp writes them) of sockets listening on ``port``."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(":", 1)
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.add(addr)
    return out


def test_binds_127_0_0_1_only(app):
    assert app.server.get_host() == "127.0.0.1"
    assert app.url == f"http://127.0.0.1:{app.port}"
    assert listening_addresses(app.port) == {"0100007F"}  # 127.0.0.1, and no 0.0.0.0 / :: socket
    with socket.create_connection(("127.0.0.1", app.port), timeout=2):
        pass


def test_no_browser_message_can_open_a_share_tunnel(app, monkeypatch):
    import viser
    import viser._viser as viser_module
    from websockets.sync.client import connect

    created = []
    monkeypatch.setattr(
        viser_module, "ViserTunnel", lambda *a, **k: created.append(a) or pytest.fail("tunnel")
    )
    # The share button is hidden in the theme every client receives.
    themes = [
        m
        for m in app.server._websock_server._broadcast_buffer.message_from_id.values()
        if type(m).__name__ == "ThemeConfigurationMessage"
    ]
    assert themes and all(not m.show_share_button for m in themes)
    # A client sends what the share button would send, straight over the websocket.
    with connect(
        f"ws://127.0.0.1:{app.port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
    ) as ws:
        ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
        ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
        wait_for(lambda: app.server.share_refused >= 2, timeout=10)
        ws.send(msgspec.msgpack.encode({"type": "ShareUrlDisconnect"}))
        time.sleep(0.3)
    assert app.server.request_share_url() is None
    assert created == [] and app.server._share_tunnel is None


@pytest.mark.slow
def test_a_new_tab_sends_its_visibility_again_while_its_page_loads(app, monkeypatch):
    """A tab's visibility of the shared nodes goes to it alone, on a stream viser does not order with its
    broadcast of the nodes themselves; so a new tab sends it again 1 s and 2 s later, and on
    (test_tab_views)."""
    import viser
    from websockets.sync.client import connect

    from dashboard import viser_internals

    sent: list[float] = []
    monkeypatch.setattr(
        viser_internals,
        "send_node_visibility",
        lambda client, name, visible: sent.append(time.monotonic()) if name == "/uav/model" else None,
    )
    camera = {
        "type": "ViewerCameraMessage",
        **dict(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 10.0), fov=1.0, near=0.1, far=100.0),
        **dict(image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0)),
    }
    with connect(
        f"ws://127.0.0.1:{app.port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
    ) as ws:
        ws.send(msgspec.msgpack.encode(camera))  # viser counts a page as connected at its first camera
        wait_for(lambda: len(sent) >= 3, timeout=30)
    assert sent[1] - sent[0] >= 0.9 and sent[2] - sent[1] >= 0.9, sent


# ---------------------------------------------------------------------------------------------- scene


def test_scene_has_the_stable_nodes(app):
    s = app.scene
    assert s.sensors.name == "/wsn/sensors" and len(s.sensors.points) == 40
    assert s.sensors.points.dtype == np.float32
    assert s.route.name == "/uav/route" and s.drops.name == "/uav/drops"
    assert s.sinks.name == "/wsn/sinks" and s.uav.name == "/uav/model"
    assert s.baseline_route.name == "/baseline/route" and s.central.name == "/wsn/central"
    assert s.uav_parked.name == "/uav/parked"


def test_the_uav_model_waits_at_the_route_start_and_flies_only_when_asked(app):
    """By default the model waits above the base at flight height, facing its first leg, and the drawing loop
    does not move it (each move makes every page redraw); a view that flies it moves it along the route."""
    from dashboard import scene as sb
    from dashboard.view_options import ViewOptions

    s = app.scene
    wait_for(lambda: app.frames > 3)
    assert app.view.fly_uav is False
    assert s.uav_parked.visible and not s.uav.visible
    climb = s.route_segments[0][0]  # the base station, then the same point at flight height
    np.testing.assert_allclose(climb[0, :2], climb[1, :2])
    assert climb[1, 2] > climb[0, 2]
    np.testing.assert_allclose(s.uav_parked.position, climb[1], atol=1e-6)
    _, yaw = sb.polyline_pose(s._route_points, float(climb[1, 2] - climb[0, 2]))
    np.testing.assert_allclose(s.uav_parked.wxyz, sb.yaw_quaternion(yaw), atol=1e-6)
    parked = np.array(s.uav.position, copy=True)
    time.sleep(0.5)
    np.testing.assert_array_equal(s.uav.position, parked)  # no page flies it: not moved at all
    flying = ViewOptions(fly_uav=True)
    s.advance_uav(5.0, app.latest.uav.speed_mps, flying)
    assert not np.allclose(s.uav.position, parked)
    s.advance_uav(5.0, app.latest.uav.speed_mps, ViewOptions())  # parked view: the flying one stays put
    moved = np.array(s.uav.position, copy=True)
    s.advance_uav(5.0, app.latest.uav.speed_mps, ViewOptions())
    np.testing.assert_array_equal(s.uav.position, moved)


def one_battery_flies_it(app) -> None:
    """A battery that flies every route of the small scenario in one sortie (the early, random routes need
    two with the default one, and are then drawn as two loops: test_trade_off)."""
    typed(app.panel.uav.fields["battery_wh"], "10000")
    wait_for(lambda: app.latest.uav.battery_wh == 10000.0 and app.frames > 3)


def test_route_points_change_after_a_few_training_steps(app):
    one_battery_flies_it(app)
    node = app.scene.route
    before = np.array(app.scene.route_segments[0], copy=True)
    app.start()
    wait_for(lambda: not np.array_equal(app.scene.route_segments[0], before) and app.latest.epoch >= 5)
    pts = app.scene.route_segments[0]
    k = app.latest.scenario.num_clusters
    assert pts.shape == (k + 3, 2, 3)  # base up, K+1 legs at h, base down
    # The same node, updated in place and padded to the scenario's bound with zero-length segments (a tab's
    # own visibility of a replaced node would be lost): see test_tab_views' replay test.
    assert app.scene.route is node
    padding = np.asarray(node.points)[k + 3 :]
    bound = route_segment_bound(app.latest.scenario)
    assert bound >= 4 * k  # room for K sorties and the dashes of those over the battery
    assert len(padding) == bound - (k + 3) and np.allclose(padding[:, 0], padding[:, 1])


def test_flight_height_moves_the_route(app):
    one_battery_flies_it(app)
    frame = app.scene.frame
    typed(app.panel.uav.height, "250.0")
    wait_for(lambda: app.latest.scenario.flight_height_m == 250.0)
    z = frame.z(250.0)
    k = app.latest.scenario.num_clusters

    def drawn_at(points, n):
        points = np.asarray(points)
        return len(points) == n and np.isclose(points[:, 0, 2], z).all()

    wait_for(
        lambda: drawn_at(app.scene.route_segments[0][1:-1], k + 1) and drawn_at(app.scene.drops.points, k)
    )


# ---------------------------------------------------------------------------------------------- controls


def test_lr_nop_control_changes_the_optimizers_learning_rate(app):
    agent = app.panel.learning.agents["NOP"]
    slider, number = agent.lr_slider, agent.lr
    for value in (0.0004, 0.00004, 0.002):  # the paper's values, exactly
        typed(number, str(value))
        wait_for(lambda: app.trainer.game.nop.optimizer.param_groups[0]["lr"] == value)
        assert slider.value == pytest.approx(np.log10(value), abs=0.006)
    slider.value = -2.4  # log10: 10^-2.4 = 0.00398 -> shown and applied as 0.004
    wait_for(lambda: app.trainer.game.nop.optimizer.param_groups[0]["lr"] == 0.004)
    assert number.value == 0.004
    assert app.settings.nop.learning_rate == 0.004  # Reset keeps it


def test_lr_chp_and_epsilon_decay_apply_in_place(app):
    game = app.trainer.game
    typed(app.panel.learning.agents["CHP"].lr, "0.01")
    typed(app.panel.learning.agents["NOP"].eps_growth, "1.0002")
    wait_for(lambda: app.latest.learning_rate_chp == 0.01 and app.latest.epsilon_growth_nop == 1.0002)
    assert app.trainer.game is game  # no restart


def test_changing_the_uav_mass_changes_the_energy_shown(app):
    wait_for(lambda: "Best energy" in app.panel.status.content)
    before = best_energy_kj(app)
    typed(app.panel.uav.fields["mass_kg"], "5.0")
    wait_for(lambda: app.latest.uav.mass_kg == 5.0)
    wait_for(lambda: best_energy_kj(app) != before)
    assert best_energy_kj(app) > before
    assert app.settings.uav.mass_kg == 5.0


def test_bad_input_is_explained_and_leaves_the_run_untouched(app):
    game, uav = app.trainer.game, app.latest.uav
    typed(app.panel.uav.fields["mass_kg"], "-1.0")
    assert "Mass m (kg)" in app.panel.uav.message.content and "-1" in app.panel.uav.message.content
    assert app.panel.uav.fields["mass_kg"].text.value == "2"  # the value in force is shown again
    typed(app.panel.uav.fields["speed_mps"], "0.0")
    assert "Speed v_UAV (m/s) must be a finite number > 0" in app.panel.uav.message.content
    typed(app.panel.learning.agents["NOP"].lr, "5.0")
    assert "LR_NOP must be" in app.panel.learning.message.content
    fields = app.panel.scenario.fields
    fields["num_clusters"].text.value = "1"
    app.panel.scenario.new_scenario.value = True
    assert "Clusters K must be an integer >= 2" in app.panel.scenario.message.content
    fields["num_clusters"].text.value = "300"
    app.panel.scenario.new_scenario.value = True
    assert "Sensors must be >= Clusters K (300)" in app.panel.scenario.message.content
    assert fields["num_clusters"].text.value == "20" and fields["num_clusters"].value == 20  # restored
    time.sleep(0.3)
    assert app.trainer.game is game and app.latest.uav == uav
    assert app.trainer.game.nop.optimizer.param_groups[0]["lr"] == app.latest.learning_rate_nop != 5.0


def test_a_draft_is_applied_only_when_committed_and_exactly_once(app):
    """The keystrokes of `15` change nothing; Enter applies 15 once; a refusal restores the field."""
    speed = app.panel.uav.fields["speed_mps"]
    posted = []
    original = app.post
    app.post = lambda command: posted.append(command) or original(command)
    try:
        for draft in ("1", "15"):
            speed.text.value = draft
            assert app.settings.uav.speed_mps == 10.0 and posted == []
        assert "not applied yet" in app.panel.uav.group.pending_line.content
        speed.text.value = "15\n"
        speed.text.value = "15\n"  # a second Enter has nothing new to apply
        assert app.settings.uav.speed_mps == 15.0 and len(posted) == 1
        assert app.panel.uav.group.pending_line.content == ""
        typed(speed, "10")
        assert len(posted) == 2
        lr = app.panel.learning.agents["NOP"].lr
        in_force = lr.value
        for bad in ("10", "0", "-1", "abc"):
            typed(lr, bad)
            assert lr.value == in_force and len(posted) == 2
            assert lr.text.value == format_rate(in_force)  # the value in force is shown again
            assert "LR_NOP" in app.panel.learning.message.content
    finally:
        app.post = original


def test_scientific_notation_and_integers_are_taken_as_typed(app):
    """4e-5 is the paper's LR_NOP; 2.5 propellers are refused, not read as 25."""
    agent = app.panel.learning.agents["NOP"]
    typed(agent.lr, "4e-5")
    wait_for(lambda: app.trainer.game.nop.optimizer.param_groups[0]["lr"] == 4e-5)
    assert agent.lr_slider.value == pytest.approx(np.log10(4e-5), abs=0.006)
    propellers = app.panel.uav.fields["num_propellers"]
    typed(propellers, "2.5")
    assert app.settings.uav.num_propellers == 4 and propellers.text.value == "4"
    assert "Propellers n_p must be an integer, got '2.5'" in app.panel.uav.message.content
    typed(agent.lr, "0.01")


def test_each_uav_field_is_validated_on_its_own(app):
    """A refused mass names its field and does not hold a good speed hostage; fixing it applies only it."""
    fields = app.panel.uav.fields
    typed(fields["mass_kg"], "-1")
    assert "Mass m (kg)" in app.panel.uav.message.content
    typed(fields["speed_mps"], "12")
    assert (
        "Speed v_UAV (m/s) = 12 applied" in app.panel.uav.message.content
        and "Mass" not in app.panel.uav.message.content
    )
    wait_for(lambda: app.latest.uav.speed_mps == 12.0)
    assert app.settings.uav.mass_kg == 2.0
    typed(fields["mass_kg"], "abc")
    assert (
        fields["mass_kg"].text.value == "2"
        and "Mass m (kg) must be a number, got 'abc'" in app.panel.uav.message.content
    )
    h = app.settings.scenario.flight_height_m
    typed(app.panel.uav.height, "20000")
    assert app.settings.scenario.flight_height_m == h and app.panel.uav.height.text.value == show_number(h)
    assert "Flight height h (m) must be a number in [0, 10000], got 20000" in app.panel.uav.message.content
    # Drafts in two fields, then Apply: each is judged on its own.
    fields["mass_kg"].text.value = "3"
    fields["idle_power_w"].text.value = "-5"
    app.panel.uav.group.apply_button.value = True  # a click
    assert app.settings.uav.mass_kg == 3.0 and app.settings.uav.idle_power_w == UavParams().idle_power_w
    assert "P_idle (W) must be" in app.panel.uav.message.content
    typed(fields["speed_mps"], "10")
    typed(fields["mass_kg"], "2")


def test_pause_stops_the_epoch_counter_shown(app):
    app.panel.run.start.value = True  # a click
    wait_for(lambda: epoch_shown(app) >= 5)
    app.panel.run.pause.value = True
    wait_for(lambda: "paused" in app.panel.status.content)
    time.sleep(0.4)
    stopped = epoch_shown(app)
    time.sleep(0.8)
    assert epoch_shown(app) == stopped
    app.panel.run.resume.value = True
    wait_for(lambda: epoch_shown(app) > stopped)


def test_a_pause_click_is_shown_at_once_while_the_epoch_under_way_finishes(app):
    """The game applies Pause between epochs (up to a second at 100 clusters); the status
    says "pausing" as soon as the click arrives, then "paused" once the game has applied it."""
    app.start()
    wait_for(lambda: app.latest.epoch >= 2)
    game = app.trainer.game
    entered, gate = threading.Event(), threading.Event()
    step = game.step

    def held_step():  # an epoch that lasts until the test lets it finish
        entered.set()
        gate.wait(10)
        return step()

    game.step = held_step
    assert entered.wait(10)
    app.panel.run.pause.value = True  # a click, while the epoch is under way
    assert "**pausing**" in app.panel.status.content and not app.latest.paused
    gate.set()
    wait_for(lambda: "**paused**" in app.panel.status.content)
    assert app.latest.paused
    app.panel.run.resume.value = True
    wait_for(lambda: "**training**" in app.panel.status.content)


@pytest.mark.slow
def test_step_one_round_pauses_at_the_end_of_the_round(app):
    app.panel.run.step_round.value = True
    wait_for(lambda: app.latest.round == 1 and app.latest.paused, timeout=30)


def test_a_training_error_is_shown_and_reset_works(app):
    app.start()
    wait_for(lambda: app.latest.epoch >= 3)

    def broken_step():
        raise RuntimeError("simulated failure")

    app.trainer.game.step = broken_step
    wait_for(lambda: "simulated failure" in app.panel.status.content)
    assert "stopped by an error" in app.panel.status.content
    assert app.server.get_port() == app.port  # still serving
    app.panel.run.reset.value = True
    wait_for(
        lambda: "ready" in app.panel.status.content and "simulated failure" not in app.panel.status.content
    )
    app.panel.run.start.value = True
    wait_for(lambda: app.latest.epoch >= 3 and not app.latest.error)


def test_reset_builds_the_game_from_the_current_settings(app):
    app.panel.run.algo.value = "G-F DQN"
    app.panel.run.seed.text.value = "7"
    app.panel.run.nop_epochs.text.value = "120"
    old = app.trainer.game
    app.panel.run.reset.value = True
    wait_for(lambda: app.trainer.game is not old)
    game = app.trainer.game
    assert game.algo == "gf-dqn" and game.seed == 7 and game.params.nop_epochs == 120
    assert game.nop.optimizer.param_groups[0]["lr"] == 0.004  # Table 1, DQN column


def test_new_scenario_rebuilds_the_deployment_and_resets(app):
    f = app.panel.scenario.fields
    f["num_sensors"].text.value = "30"
    f["num_clusters"].text.value = "5"
    f["width_m"].text.value = "3000.0"
    app.panel.scenario.new_scenario.value = True
    wait_for(lambda: app.latest.scenario.num_clusters == 5)
    wait_for(lambda: len(app.scene.sensors.points) == 30)
    assert np.asarray(app.scene.sensors.points)[:, 0].max() <= 3.0 + 1e-6  # km: the 3 km wide area
    wait_for(lambda: app.baseline.result(app.latest.scenario) is not None, timeout=30)
    # the legend names the grid drawn for the new area (250 m cells over 3 km, not the paper's 500 m)
    assert app.scene.frame.cell == 250.0
    wait_for(lambda: "grid: 250 m cells, 500 m sections" in app.panel.view.legend.content)


def test_comparison_panel_shows_both_energies_the_saving_and_moved_sinks(app):
    app.start()
    wait_for(
        lambda: "Energy saving of the game's best route: **" in app.panel.results.comparison.content,
        timeout=30,
    )
    text = app.panel.results.comparison.content
    assert re.search(r"\| Energy E_total \| [\d,.]+ kJ \| \*\*[\d,.]+ kJ\*\* \|", text)
    assert re.search(r"\*\*\d+ of 8\*\* clusters moved their sink", text)
    assert len(re.findall(r"^\| C\d+ \|", text, flags=re.MULTILINE)) == 8


# ---------------------------------------------------------------------------------------------- files


def upload_event(name: str, content: bytes):
    return SimpleNamespace(
        client=None, target=SimpleNamespace(value=SimpleNamespace(name=name, content=content))
    )


def test_load_scenario_json_from_the_browser(app):
    other = small_scenario(seed=5)
    app.panel.scenario._on_load_scenario(upload_event("mine.json", json.dumps(other.to_dict()).encode()))
    wait_for(lambda: np.array_equal(app.latest.scenario.positions, other.positions))
    assert "40 sensors, 8 clusters" in app.panel.scenario.message.content


def test_load_gtsp_file(app):
    text = "\n".join(
        [
            "NAME : tiny",
            "TYPE : GTSP",
            "DIMENSION : 6",
            "GTSP_SETS : 3",
            "EDGE_WEIGHT_TYPE : EUC_2D",
            "NODE_COORD_SECTION",
            "1 0 0",
            "2 10 0",
            "3 50 50",
            "4 60 50",
            "5 0 90",
            "6 10 90",
            "GTSP_SET_SECTION",
            "1 1 2 -1",
            "2 3 4 -1",
            "3 5 6 -1",
            "EOF",
            "",
        ]
    )
    app.panel.scenario._on_load_scenario(upload_event("tiny.gtsp", text.encode()))
    wait_for(lambda: app.latest.scenario.num_clusters == 3 and not app.latest.scenario.has_base)


def test_bad_uploads_are_refused_with_a_message(app):
    scenario = app.latest.scenario
    app.panel.scenario._on_load_scenario(upload_event("broken.json", b"{not json"))
    assert (
        "broken.json" in app.panel.scenario.message.content and "JSON" in app.panel.scenario.message.content
    )
    assert "/tmp" not in app.panel.scenario.message.content
    app.panel.scenario._on_load_sensors(upload_event("big.csv", b"x" * (app.config.max_upload_bytes + 1)))
    assert "limit" in app.panel.scenario.message.content
    time.sleep(0.2)
    assert app.latest.scenario is scenario


def test_load_sensors_csv_clusters_them(app):
    rng = np.random.default_rng(1)
    pts = np.vstack([c + rng.normal(0, 30, (6, 2)) for c in ([0, 0], [1000, 0], [0, 1000], [1000, 1000])])
    csv = "x,y\n" + "\n".join(f"{x:.1f},{y:.1f}" for x, y in pts)
    app.panel.scenario.fields["num_clusters"].text.value = "4"
    app.panel.scenario._on_load_sensors(upload_event("field.csv", csv.encode()))
    wait_for(lambda: app.latest.scenario.num_sensors == 24 and app.latest.scenario.num_clusters == 4)


def test_export_plan_downloads_the_best_route(app):
    result = app.result().to_dict()  # the solver's document, training figures included
    assert {"order", "wall_s", "equilibria", "env_steps"} <= set(result)
    assert result["seed"] == app.trainer.settings.seed and result["algo"] == app.latest.algo
    name, data = app.export_plan("geojson")
    assert name.endswith(".geojson")
    doc = json.loads(data)
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("sink") == 8 and "route" in kinds
    csv_name, csv = app.export_plan("csv")
    assert csv_name.endswith(".csv") and csv.count(b"\n") >= 9
    app.panel.mission.export_format.value = "plan"  # the generated scenario has no lat/lon origin
    app.panel.mission.export_plan.value = True
    assert "geo-referenced" in app.panel.mission.message.content


def test_local_search_switches_apply_on_reset(app):
    game = app.trainer.game
    assert game.params.local_search and game.params.restart_at_equilibrium
    app.panel.run.local_search.value = False
    app.panel.run.play_on.value = False
    assert app.settings.game.local_search is False and app.settings.game.restart_at_equilibrium is False
    assert app.trainer.game is game and game.params.local_search  # the running game is untouched
    app.reset()
    wait_for(lambda: app.trainer.game is not game)
    assert not app.trainer.game.params.local_search and not app.trainer.game.params.restart_at_equilibrium
