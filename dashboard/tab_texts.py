"""Pure parts of the per-tab views (``dashboard.tab_view``): texts, which layers a tab shows, sensor picking.

Nothing here imports viser, so each can be tested without a server.
"""

from __future__ import annotations

import numpy as np

from core.game.compare import Breakdown, PickedRoute
from core.game.timeline import TimelinePoint
from core.model.scenario import Scenario
from dashboard.scene_paths import (
    BASELINE_ROUTE,
    HULLS,
    SCALE_BAR_LABEL,
    SINK_OFFSETS,
    SINKS,
    UAV_DROPS,
    UAV_MODEL,
    UAV_PARKED,
    UAV_ROUTE,
    cluster_label,
)
from dashboard.texts import format_energy, format_length
from dashboard.view_options import ViewOptions

SORTS = {
    "energy saved": ("energy_saved_j", True),
    "distance moved": ("moved", True),
    "visit order": ("position", False),
    "cluster": ("cluster", False),
}
"""The per-cluster table's sort choices: (``ClusterRow`` field, descending)."""

SHOW_CHOICES = {"Game": (True, False), "Central": (False, True), "Both": (True, True)}
"""Which of (game route, central-sink route) a tab's scene draws."""

LIVE_LAYERS = (UAV_ROUTE, UAV_DROPS, UAV_PARKED, SINKS, SINK_OFFSETS)
"""The shared scene's nodes that draw the live game route by default (hidden in a tab that replays); a tab
that flies the UAV shows the flying model, ``UAV_MODEL``, instead of the parked one."""

ROUTE_CHOICES = {"best route so far": "best", "best + current route": "best + current"}
"""The View tab's "Route drawn (this tab)": the ``ViewOptions.route`` of each choice (the second draws the
partners' current route too, thin)."""


def live_visibility(options: ViewOptions, replaying: bool) -> dict[str, bool]:
    """Visibility of the live layer's nodes (shared or the tab's own copy, by their shared names)."""
    live = options.show_game_route and not replaying
    return {
        UAV_ROUTE: live,
        UAV_DROPS: live,
        UAV_MODEL: live and options.show_uav and options.fly_uav,
        UAV_PARKED: live and options.show_uav and not options.fly_uav,
        SINKS: live,
        SINK_OFFSETS: live,
        BASELINE_ROUTE: options.show_central_route,
        SCALE_BAR_LABEL: True,
    }


def layer_visibility(options: ViewOptions, replaying: bool, num_clusters: int) -> dict[str, bool]:
    """Visibility of each shared scene node in a tab with ``options`` (replaying: the live route is hidden).

    "Central" alone hides the game's sinks and drop lines too, so only the central-sink route is on screen.
    A tab that draws its own live layer (``ViewOptions.own_live_layer``) hides the shared one.
    """
    own = options.own_live_layer
    out = {name: shown and not own for name, shown in live_visibility(options, replaying).items()}
    out[HULLS] = options.show_hulls
    for k in range(num_clusters):
        out[cluster_label(k)] = options.show_labels
    return out


def breakdown_markdown(b: Breakdown | None, sort: str, metric: bool = True, limit: int = 100) -> str:
    """The per-cluster table: sink moved, tour length and energy saved, sorted as the tab chose."""
    if b is None:
        return "Waiting for the central-sink route…"
    key, descending = SORTS.get(sort, SORTS["energy saved"])
    unit = "m" if metric else "units"
    rows = [
        f"| C{r.cluster_id} | {r.position} | {r.central_node} → {r.sink_node} | {r.moved:,.0f} | "
        f"{r.length_saved:,.0f} | {r.energy_saved_j / 1e3:,.2f} |"
        for r in b.sorted(key, descending)[:limit]
    ]
    return "\n".join(
        [
            f"**{b.moved_count} of {len(b.rows)}** sinks moved. Saving of the game's best route over the "
            f"central-sink route: **{format_energy(b.energy_saved_j)}** "
            f"({format_length(b.length_saved, metric)} shorter).",
            "",
            f"| Cluster | Visit | Central → sink (node) | Moved ({unit}) | Tour saved ({unit}) "
            "| Energy saved (kJ) |",
            "|:--|--:|:-:|--:|--:|--:|",
            *rows,
            f"| *order & pairs* | | | | {b.rest_length:,.0f} | {b.rest_energy_j / 1e3:,.2f} |",
            "",
            "*Saved* = how much longer the game's route gets with only that sink put back at its central "
            "node. *Order & pairs*: the rest of the saving (another visiting order, neighbouring sinks that "
            "moved together).",
        ]
    )


def replay_markdown(point: TimelinePoint | None, live: bool, last_epoch: int, energy) -> str:
    """What the tab's replay shows: the epoch, round, partner, equilibria and the routes' energies."""
    if point is None:
        return "No game yet."
    head = (
        f"**Live** (epoch {last_epoch}): the scene follows the game."
        if live
        else f"**Replay: epoch {point.epoch} of {last_epoch}** (purple route; press Live to follow the game)"
    )
    lines = [head]
    if point.round is not None:
        lines.append(
            f"Round {point.round + 1} · {point.partner} training · Nash equilibria so far: {point.equilibria}"
        )
    elif point.epoch == 0:
        lines.append("Before the first epoch (the central nodes, a random order).")
    if point.best is not None:
        cur = format_energy(energy(point.current.tour_length)) if point.current is not None else "–"
        lines.append(f"Best route then: **{format_energy(energy(point.best.tour_length))}** · current: {cur}")
    else:
        lines.append("No route recorded for this epoch (the run was resumed later).")
    return "\n\n".join(lines)


def pick_markdown(
    picked: PickedRoute | None,
    game_energy_j: float | None,
    scenario: Scenario | None,
    central_energy_j=None,
    game_cost_j: float | None = None,
    sensor_weight: float = 0.0,
) -> str:
    """The hand-picked route's energy next to the game's best (and the central-sink route's).

    With a sensor weight W > 0 the game minimises the UAV's energy plus W x the sensors' energy per
    collection round: ``game_cost_j`` (the game's best priced so) and ``picked.cost_j`` are then what is
    compared."""
    if picked is None or scenario is None:
        return (
            "Tick the box, then click a sensor in the scene: it becomes its cluster's sink (click it again "
            "to release it). The other sinks and the visiting order are then the best the local search finds."
        )
    ids = ", ".join(
        f"C{int(scenario.cluster_ids[c])}: {int(scenario.node_ids[picked.heads[c]])}" for c in picked.fixed
    )
    lines = [f"Your sinks: {ids or '(none)'}"]
    weighted = sensor_weight > 0 and game_cost_j is not None
    if weighted:
        lines.append(
            f"Your route (best order): UAV {format_energy(picked.energy_j)}, cost with the sensors "
            f"(W = {sensor_weight:g}) **{format_energy(picked.cost_j)}** (orange)"
        )
    else:
        lines.append(f"Your route (best order): **{format_energy(picked.energy_j)}** (orange)")
    if game_energy_j is not None:
        mine, theirs = (picked.cost_j, game_cost_j) if weighted else (picked.energy_j, game_energy_j)
        diff = mine - theirs
        verdict = (
            "you beat the game!" if diff < -1e-6 else ("a tie" if abs(diff) <= 1e-6 else "the game wins")
        )
        if weighted:
            lines.append(
                f"The game's best: UAV {format_energy(game_energy_j)}, cost **{format_energy(theirs)}** · "
                f"difference in cost {diff / 1e3:+,.2f} kJ: {verdict}"
            )
        else:
            lines.append(
                f"The game's best: **{format_energy(game_energy_j)}** · "
                f"difference {diff / 1e3:+,.2f} kJ: {verdict}"
            )
    if central_energy_j is not None:
        lines.append(f"Central-sink route: {format_energy(central_energy_j)}")
    lines.append(f"(found in {picked.wall_s * 1e3:,.0f} ms)")
    return "\n\n".join(lines)


def nearest_sensor(
    sensors_xy: np.ndarray, ray_origin, ray_direction, radius: float, plane_z: float = 0.0
) -> int | None:
    """The sensor (row of ``sensors_xy``, scene coordinates) nearest to where a click's ray meets the ground.

    None when the ray does not come down to the plane or no sensor lies within ``radius`` of the hit point.
    """
    o = np.asarray(ray_origin, dtype=float)
    d = np.asarray(ray_direction, dtype=float)
    if abs(d[2]) < 1e-12:
        return None
    t = (plane_z - o[2]) / d[2]
    if t <= 0:
        return None
    hit = o[:2] + t * d[:2]
    dist = np.linalg.norm(np.asarray(sensors_xy, dtype=float) - hit, axis=1)
    i = int(np.argmin(dist))
    return i if dist[i] <= radius else None


def toggle_pick(scenario: Scenario, picks: dict[int, int], node: int) -> dict[int, int]:
    """Clicking ``node`` makes it its cluster's sink; clicking the cluster's pick again frees the cluster."""
    c = int(scenario.cluster[node])
    out = dict(picks)
    if out.get(c) == node:
        del out[c]
    else:
        out[c] = int(node)
    return out
