"""Helpers the tests share: tiny scenarios with a brute-force optimum, result documents built by hand, the
sensor files and the tiny experiment jobs. Fixtures live in the conftest.py files; test modules import
helpers from here only, never from one another."""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from core.experiments.protocol import JobSpec, TableProtocol, table_jobs
from core.missions import geo
from core.model.energy import flight_power, hover_power, total_energy
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import Scenario, generate_scenario

REPO = Path(__file__).resolve().parents[1]
INSTANCES = REPO.parent / "shared" / "instances"
"""The shared GTSPLIB instances, with their known optima."""
EXPORT_UAV = UavParams(transmission_rate_bps=2.0e5, speed_mps=12.0)
"""The UAV of the export tests' hand-made results."""

TINY_SCENARIO = ScenarioParams(num_sensors=30, num_clusters=6)
TINY_GAME = GameParams(nop_epochs=32, rounds=2, chp_max_epochs=10, chp_patience=5, nop_parallel_tours=8)
TINY = TableProtocol("tiny", "tiny protocol", "gf-dueling", "dueling", (0.01,))


def brute_force_optimum(scenario: Scenario) -> tuple[float, np.ndarray, np.ndarray]:
    """Exact optimum (length, heads, order) by enumerating orders; heads by a layered shortest path.

    For a fixed order the best heads are a shortest path through the clusters' layers, so this is exact.
    Feasible for K <= 8.
    """
    k = scenario.num_clusters
    d = scenario.distance_matrix
    members = scenario.members
    best = (np.inf, None, None)
    first = [] if scenario.has_base else [0]
    rest = [c for c in range(k) if c not in first]
    for perm in itertools.permutations(rest):
        order = list(first) + list(perm)
        starts = [scenario.base_index] if scenario.has_base else list(members[order[0]])
        for start in starts:
            # cost[j] = shortest path from start to member j of the current layer
            if scenario.has_base:
                layer = members[order[0]]
                cost = d[start, layer]
                back = [np.full(len(layer), -1)]
                layers = [layer]
                remaining = order[1:]
            else:
                layer = np.array([start])
                cost = np.zeros(1)
                back = [np.array([-1])]
                layers = [layer]
                remaining = order[1:]
            for c in remaining:
                nxt = members[c]
                total = cost[:, None] + d[np.ix_(layers[-1], nxt)]
                back.append(total.argmin(axis=0))
                cost = total.min(axis=0)
                layers.append(nxt)
            end = scenario.base_index if scenario.has_base else start
            final = cost + d[layers[-1], end]
            j = int(final.argmin())
            if final[j] < best[0] - 1e-9:
                heads_in_order = []
                for li in range(len(layers) - 1, -1, -1):
                    heads_in_order.append(int(layers[li][j]))
                    j = int(back[li][j])
                heads_in_order.reverse()
                heads = np.empty(k, dtype=np.int64)
                heads[order] = heads_in_order
                best = (float(final.min()), heads, np.array(order))
    return best


def limbic_scenario(seed: int = 0, clusters: int = 6, per_cluster: int = 3) -> Scenario:
    """Wide clusters strung along a line: the best sinks sit on the cluster edges facing the route."""
    return generate_scenario(
        ScenarioParams(
            num_sensors=clusters * per_cluster,
            num_clusters=clusters,
            width_m=3000.0,
            depth_m=1000.0,
            cluster_spread_m=250.0,
        ),
        np.random.default_rng(seed),
        name="limbic",
    )


def latlon_csv(tmp_path: Path, n: int = 40, seed: int = 0) -> Path:
    """A geographic sensor file near Munich with ids 1000.. and per-sensor data volumes."""
    rng = np.random.default_rng(seed)
    lat = 48.137 + rng.uniform(-0.02, 0.02, n)
    lon = 11.575 + rng.uniform(-0.03, 0.03, n)
    vol = rng.integers(1, 5, n) * 1.0e6
    p = tmp_path / "sensors.csv"
    p.write_text(
        "id,lat,lon,data_volume_bits\n"
        + "".join(
            f"{1000 + i},{float(a)!r},{float(b)!r},{float(v)!r}\n"
            for i, (a, b, v) in enumerate(zip(lat, lon, vol))
        )
    )
    return p


def make_result(scenario: Scenario, order=None, uav: UavParams = EXPORT_UAV) -> dict:
    """What the solver writes, built by hand: central nodes as heads, clusters visited in ``order``."""
    k = scenario.num_clusters
    heads = scenario.central_nodes
    order = np.arange(k) if order is None else np.asarray(order)
    return {
        "instance": scenario.name,
        "algo": "hand",
        "seed": 0,
        "heads": [int(scenario.node_ids[h]) for h in heads],
        "cluster_ids": [int(c) for c in scenario.cluster_ids],
        "tour": [int(scenario.node_ids[heads[c]]) for c in order],
        "tour_length": scenario.tour_length(heads, order),
        "flight_length_m": scenario.flight_length(heads, order),
        "energy_j": float(
            total_energy(
                scenario.flight_length(heads, order), scenario.cluster_data_volume(uav.data_volume_bits), uav
            )
        ),
        "wall_s": 0.0,
        "epochs": 0,
        "equilibrium": False,
        "uav": dataclasses.asdict(uav),
        "scenario": scenario.to_dict(),
    }


def save_result(tmp_path: Path, result: dict, name: str = "result.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(result))
    return p


def plan_energy(plan: dict, origin, uav: UavParams) -> float:
    """The energy of a .plan recomputed from its own coordinates and hold times (independent of the route)."""
    items = plan["mission"]["items"]
    home = plan["mission"]["plannedHomePosition"]
    pts = [(home[0], home[1])] + [(it["params"][4], it["params"][5]) for it in items if it["command"] == 16]
    pts.append((home[0], home[1]))
    x, y = geo.to_local(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]), origin)
    length = float(np.hypot(np.diff(x), np.diff(y)).sum()) + 2 * items[0]["params"][6]
    hold = sum(it["params"][0] for it in items if it["command"] == 16)
    return flight_power(uav) / uav.speed_mps * length + hover_power(uav) * hold


def check_mavsdk_items(items, route, scenario) -> None:
    """The items MAVSDK's importer returned for one sortie's .plan match the route: count, order, commands,
    frame, the take-off at the route's start, the sinks' coordinates (to 1e-7 degree), altitude and holds."""
    assert len(items) == len(route.nodes) + 2
    assert [it.seq for it in items] == list(range(len(items)))
    assert [it.command for it in items] == [22] + [16] * len(route.nodes) + [20]
    assert all(it.frame == 3 and it.autocontinue == 1 for it in items)
    lat, lon = geo.to_latlon(route.sink_xy[:, 0], route.sink_xy[:, 1], scenario.origin_latlon)
    home_lat, home_lon = geo.to_latlon(route.start_xy[0], route.start_xy[1], scenario.origin_latlon)
    # MAVSDK stores degrees x 1e7 as integers: 1e-7 degree resolution.
    assert abs(items[0].x * 1e-7 - float(home_lat)) <= 1e-7
    assert abs(items[0].y * 1e-7 - float(home_lon)) <= 1e-7
    for it, a, b, hold in zip(items[1:-1], lat, lon, route.hold_s):
        assert abs(it.x * 1e-7 - a) <= 1e-7 and abs(it.y * 1e-7 - b) <= 1e-7
        assert it.z == pytest.approx(scenario.flight_height_m)
        assert it.param1 == pytest.approx(hold, rel=1e-6)
    assert items[0].z == pytest.approx(scenario.flight_height_m)


def record_tiny_run(root: Path, seed: int, scenario_seed: int = 0, algo: str = "gf-dueling", **game_args):
    """A finished tiny game (``TINY_GAME`` on 30 sensors in 6 clusters) recorded by ``RunRecorder`` under
    ``root`` in the folder ``<algo>-seed<seed>``; returns (that folder, the game). ``game_args``: the
    game's ``uav``, ``chp``, ``nop``."""

    from core.game.game import StackelbergGame
    from core.runs.recorder import RunRecorder

    scenario = generate_scenario(
        ScenarioParams(num_sensors=30, num_clusters=6), np.random.default_rng(scenario_seed), name="tiny"
    )
    with one_torch_thread():
        game = StackelbergGame(scenario, algo, seed, game=TINY_GAME, **game_args)
        with RunRecorder.create(root, game, instance="tiny", name=f"{algo}-seed{seed}") as recorder:
            game.run()
    return recorder.run_dir, game


def deliver(server, client_id: int, message) -> None:
    """Hand a browser message to the viser server's handlers, as viser's websocket loop does.

    In a thread of its own: after the browser tests, Playwright's loop runs in this one."""
    import asyncio
    import threading

    websock = server._websock_server
    errors: list[BaseException] = []

    def run() -> None:
        try:
            asyncio.run(websock._handle_incoming_message(client_id, message))
        except BaseException as e:
            errors.append(e)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join(30)
    if errors:
        raise errors[0]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tiny_jobs(seeds: int = 2, ref_time_limit_s: float = 0.2) -> list[JobSpec]:
    return table_jobs(TINY, seeds, scenario=TINY_SCENARIO, game=TINY_GAME, ref_time_limit_s=ref_time_limit_s)


# ------------------------------------------------------------------------------------- the dashboard


def typed(field, text: str) -> None:
    """What a person does in a typed field: the text, then Enter (a newline in the field's value)."""
    field.text.value = text
    field.text.value = text + "\n"


def wait_for(predicate, timeout: float = 20.0, interval: float = 0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout}s waiting for {predicate}")


def small_scenario(seed: int = 0):
    return generate_scenario(
        ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(seed), name="small"
    )


# ----------------------------------------------------------------------------------- browser (e2e)

VIEWPORT = {"width": 1600, "height": 900}

# A scene node's visibility in a page (null while the node is missing).
VISIBLE = """(name) => {
  const node = window.__viserSceneTree.getState()[name];
  if (!node) return null;
  return node.visibility === undefined ? true : node.visibility;
}"""

PERSON_DELAY_MS = 80
PAUSE_BEFORE_ENTER_MS = 300
"""A person's pause between the last key and Enter (or Tab)."""


@contextlib.contextmanager
def one_torch_thread():
    """Train on one torch thread while the block runs (a browser's software WebGL needs the other core);
    the thread count is restored after."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


@contextlib.contextmanager
def paper_dashboard(**changes):
    """A dashboard on the paper's scenario (seed 0) with the Table 1 budget, training at once on one torch
    thread, pages opening with the UAV model hidden; ``changes``: other config fields."""
    from core.model.scenario import paper_scenario
    from dashboard.app import DashboardApp, DashboardConfig

    defaults = {"game": GameParams(nop_epochs=4000, rounds=5), "autostart": True, "show_uav": False}
    with one_torch_thread():
        a = DashboardApp(
            DashboardConfig(
                port=0, scenario=paper_scenario(0), baseline_time_limit_s=1.0, **{**defaults, **changes}
            )
        )
        try:
            assert a.trainer.wait_ready(60)
            yield a
        finally:
            a.close()


@contextlib.contextmanager
def small_dashboard(**changes):
    """A dashboard on a generated 8-cluster scenario, waiting for Start, pages opening with the UAV model
    hidden (no pose updates, so the browser redraws only for changes); ``changes``: other config fields
    (``game`` included)."""
    from dashboard.app import DashboardApp, DashboardConfig

    scenario = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    defaults = {"game": GameParams(nop_epochs=400, rounds=2), "uav_hz": 4.0, "show_uav": False}
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=scenario,
            autostart=False,
            baseline_time_limit_s=0.5,
            **{**defaults, **changes},
        )
    )
    try:
        assert a.trainer.wait_ready(60)
        yield a
    finally:
        a.close()


@contextlib.contextmanager
def dashboard_page(browser, url: str, timeout_ms: float = 60_000, size: tuple[int, int] = (1440, 900)):
    """A page on ``url`` (``size``: its window, 1440 x 900 by default), loaded up to its control tabs (each
    wait up to ``timeout_ms``); closed on exit."""
    p = browser.new_page(viewport={"width": size[0], "height": size[1]})
    p.set_default_timeout(timeout_ms)
    try:
        p.goto(url)
        p.get_by_role("tab", name="UAV").wait_for()
        yield p
    finally:
        p.close()


def field(page, label: str):
    """The typed field (a one-line textarea) whose label reads ``label``."""
    return page.locator(
        f"xpath=//label[normalize-space(.)='{label}']/ancestor::div[.//textarea][1]//textarea"
    ).first


def type_into(page, label, text, then="Enter", delay=PERSON_DELAY_MS, pause=PAUSE_BEFORE_ENTER_MS) -> None:
    """Select the field's text, type ``text`` key by key, then press ``then`` (Enter, Tab or nothing)."""
    box = field(page, label)
    box.click()
    page.keyboard.press("Control+A")
    page.keyboard.type(text, delay=delay)
    if then:
        page.wait_for_timeout(pause)
        page.keyboard.press(then)


def says(page, app_message, text: str, timeout: float = 10.0) -> None:
    """The page shows ``text`` (the tab's message line, on the server: ``app_message()``)."""
    try:
        page.get_by_text(text).first.wait_for(timeout=timeout * 1000)
    except Exception:
        raise AssertionError(f"{text!r} not on the page; the server's line: {app_message()!r}") from None


def shows(page, label: str, text: str) -> None:
    box = field(page, label)
    deadline = time.monotonic() + 10
    while box.input_value() != text and time.monotonic() < deadline:
        time.sleep(0.05)
    assert box.input_value() == text


def eventually(predicate, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


# ------------------------------------------------------------------------------- the page's layout

LAYOUT_VIEWPORTS = [(1280, 720), (1440, 900), (1920, 1080)]
"""The window sizes the layout tests check (a laptop, the docs' screenshot, a desktop)."""

PANEL_RECTS = """() => {
  // The floating panels and the docked control panel as the page shows them: [name, x, y, w, h], the name
  // being the start of the panel's text.
  const rect = (e) => { const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; };
  const out = [...document.querySelectorAll('[data-floating-window]')]
    .filter((e) => e.getClientRects().length)
    .map((e) => [e.innerText.trim().slice(0, 40), ...rect(e)]);
  for (const e of document.querySelectorAll('[data-dock-region]')) {
    if (e.getClientRects().length && e.innerText.trim()) out.push(['controls', ...rect(e)]);
  }
  return out;
}"""


def close_notifications(page) -> None:
    """Close the notifications in the page's corner (a software-WebGL browser gets one on every load)."""
    for button in page.locator(".mantine-Notification-closeButton").all():
        with contextlib.suppress(Exception):
            button.click(timeout=2000)


def overlap(a, b) -> float:
    """The area two [x, y, w, h] rectangles share (0 when they only touch)."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)
