"""The panel's texts: pure functions of a snapshot (status, "Limbic vs central", runs) and the formats.

Nothing here imports viser, so every text the dashboard shows can be tested without a server.
"""

from __future__ import annotations

import time

import numpy as np

from core.algorithms import ALGORITHM_LABELS
from core.game.events import Snapshot
from core.model.energy import energy_conserving_percent
from core.model.scenario import Scenario
from core.model.sorties import SortiePlan
from core.runs.catalogue import RunInfo
from dashboard.baseline import CentralBaseline, baseline_energy_j
from dashboard.scene import sink_offsets_m

PAPER_LEARNING_RATES = (0.01, 0.004, 0.002, 0.001, 0.0004, 0.00004)
"""Every learning rate of the paper's Table 1 and section 5 (slider marks; typed exactly in the fields)."""
NO_RUNS = "(no runs)"
"""The runs dropdown's only option while no run is recorded."""
NO_SELECTION = "(choose a run)"
"""The runs dropdown's choice after the selected run left the listing (its folder was removed)."""


def format_energy(joules: float | None) -> str:
    """'123.4 kJ' (or MJ above 10 MJ); '-' when unknown."""
    if joules is None or not np.isfinite(joules):
        return "–"
    if abs(joules) >= 1e7:
        return f"{joules / 1e6:,.2f} MJ"
    return f"{joules / 1e3:,.1f} kJ"


def format_length(length: float, unit_is_metre: bool = True) -> str:
    if not np.isfinite(length):
        return "–"
    if unit_is_metre:
        return f"{length / 1000:,.2f} km" if length >= 1000 else f"{length:,.0f} m"
    return f"{length:,.0f}"


def format_rate(value: float) -> str:
    """A learning rate as typed: 0.004, 0.0004, 4e-05 -> '0.00004'."""
    return f"{value:.8f}".rstrip("0").rstrip(".") if value >= 1e-8 else f"{value:g}"


def training_state(
    snapshot: Snapshot | None, build_error: str | None = None, pending: str | None = None
) -> str:
    """One of 'error', 'finished', 'paused', 'ready', 'training', 'waiting', or, while a click on Pause or
    Resume (``pending``: "pause" / "resume") has not reached the game yet, 'pausing' / 'resuming'."""
    if build_error:
        return "error"
    if snapshot is None:
        return "waiting"
    if snapshot.error:
        return "error"
    if snapshot.done:
        return "finished"
    if snapshot.paused:
        state = "paused" if snapshot.epoch else "ready"
        return "resuming" if pending == "resume" else state
    return "pausing" if pending == "pause" else "training"


def pending_settled(pending: str | None, state: str) -> bool:
    """Whether the game has answered a pending Pause / Resume (``state``: ``training_state`` without it)."""
    if pending == "pause":
        return state != "training"
    if pending == "resume":
        return state not in ("paused", "ready")
    return True


_STATE_TEXT = {  # symbols DejaVu Sans has: Debian's Chromium has no emoji font
    "error": "✖ **stopped by an error**",
    "finished": "✔ **finished** – Reset or play on",
    "paused": "❚❚ **paused**",
    "pausing": "❚❚ **pausing**: the epoch under way finishes first",
    "ready": "■ **ready**: press Start",
    "resuming": "▶ **resuming**",
    "training": "▶ **training**",
    "waiting": "… building the game",
}


def status_markdown(
    snapshot: Snapshot | None, build_error: str | None = None, pending: str | None = None
) -> str:
    """The status block: state, round, partner, epoch, epsilon, best energy, equilibrium, steps/s.

    ``pending`` ("pause" / "resume"): a click the game has not applied yet, shown at once as "pausing" /
    "resuming" (the game applies commands between epochs, which take up to a second at 100 clusters)."""
    state = training_state(snapshot, build_error, pending)
    lines = [f"State: {_STATE_TEXT[state]}"]
    if build_error:
        lines.append(f"\nThe game could not be built: `{build_error}`. Fix the settings and press Reset.")
    if snapshot is None:
        return "\n\n".join(lines)
    s = snapshot
    eps_now = s.epsilon_chp if s.partner == "CHP" else s.epsilon_nop
    best_j, route, over_battery = best_route_text(s)
    lines += [
        f"Game round: **{s.round + 1}** · training: **{s.partner}** ({ALGORITHM_LABELS.get(s.algo, s.algo)}"
        + (", the CHP that sees the map)" if s.params.chp_network == "map" else ")"),
        f"Epoch: **{s.epoch}** (CHP {s.chp_epochs} · NOP {s.nop_epochs} / {s.nop_epoch_budget})",
        f"ε now: **{eps_now:.3f}** (CHP {s.epsilon_chp:.3f} · NOP {s.epsilon_nop:.3f})",
        f"Best energy: **{format_energy(best_j)}** ({route}) · current {format_energy(current_energy_j(s))}",
        *([over_battery] if over_battery else []),
        *(
            [f"Finish: kick **{s.finish[0] + 1}** of {s.finish[1]} (local search after the budget)"]
            if s.finish
            else []
        ),
        f"Nash equilibrium: **{'reached' if s.equilibrium else 'not yet'}**"
        + (
            f" ({s.equilibria}; playing on from a perturbed copy)"
            if s.equilibria > 1 or (s.equilibria and not s.done)
            else ""
        ),
        f"Steps/s: {steps_text(s, state)} · LR_CHP {format_rate(s.learning_rate_chp)}"
        f" · LR_NOP {format_rate(s.learning_rate_nop)}",
    ]
    if s.error:
        lines.append(f"✖ Error: `{s.error}` (the server keeps running; press Reset)")
    if s.notice:
        lines.append(f"⚠ {s.notice}")
    return "\n\n".join(lines)


_IDLE = {"ready": "not started", "paused": "paused", "resuming": "paused", "finished": "finished"}
"""Why no epoch runs, by state (an error's game: "stopped")."""


def steps_text(s: Snapshot, state: str) -> str:
    """Environment steps per second while epochs run (training, or pausing: the last epoch is under way);
    "– (paused)" and the like while none does, rather than the last rate the game measured."""
    if state in ("training", "pausing"):
        return f"**{s.steps_per_s:,.0f}**"
    return f"– ({_IDLE.get(state, 'stopped')})"


_PLANS: dict[tuple, tuple[Scenario, SortiePlan | None]] = {}
"""The best routes' sorties by route, UAV and fleet (the status redraws 4 times a second; a split at 100
clusters takes tens of milliseconds). Each entry keeps its scenario, so the ``id`` in its key stays its."""
_CURRENT: dict[tuple, tuple[Scenario, float]] = {}
"""The current routes' energies, kept as ``_PLANS`` (a Pause click redraws the status too: at 200
clusters the split took tens of milliseconds of that click's answer)."""


def _kept(cache: dict, s: Snapshot, heads: np.ndarray, order: np.ndarray, compute):
    """``compute()`` for the route (``heads``, ``order``) of ``s``'s scenario, UAV and fleet, kept in
    ``cache`` (the drawing loop and a click's callback may both ask: never read after a clear)."""
    key = (id(s.scenario), s.scenario.flight_height_m, s.uav, s.params.uavs, s.params.objective)
    key += (heads.tobytes(), order.tobytes())
    entry = cache.get(key)
    if entry is None:
        entry = (s.scenario, compute())
        if len(cache) >= 16:
            cache.clear()
        cache[key] = entry
    return entry[1]


def best_plan(s: Snapshot) -> SortiePlan | None:
    """The best route's sorties (``Snapshot.best_sorties``), or None when it is one flight that fits the
    usable battery (one UAV, no launch sites: eq (1), no split needed, as ``Snapshot.best_energy_j``)."""
    one_flight = float(s.energy(s.best_tour_length))
    if s.params.uavs == 1 and s.scenario.num_sites <= 1 and one_flight <= s.uav.usable_energy_j:
        return None
    return _kept(_PLANS, s, s.best_heads, s.best_order, lambda: s.best_sorties)


def current_energy_j(s: Snapshot) -> float:
    """``Snapshot.current_energy_j``, kept for the snapshot's route."""
    return _kept(_CURRENT, s, s.heads, s.order, lambda: s.current_energy_j)


def best_route_text(s: Snapshot) -> tuple[float, str, str | None]:
    """The best route for the status: its energy (J, over its sorties), what it flies ("3 sorties, 36.75 km
    flown") and, when some of its sorties exceed the usable battery, a warning that says how many of how many.

    The tour (the comparison's "Tour length") is one closed loop through the sinks; the UAV flies it split
    into battery sorties, each back to the base (or from launch sites, where the base's tour is not flown at
    all), so the distance flown is the sum of the sorties' lengths, climbs included."""
    metric = s.scenario.distance == "euclidean"
    plan = best_plan(s)
    if plan is None:
        flown = s.scenario.ground_flight_length(s.best_heads, s.best_order)  # in a wind: not the planning one
        return float(s.energy(s.best_tour_length)), f"one sortie, {format_length(flown, metric)} flown", None
    n = len(plan.sorties)
    flown = format_length(sum(x.length_m for x in plan.sorties), metric)
    sites = " from launch sites" if s.scenario.num_sites > 1 else ""
    route = f"{'one sortie' if n == 1 else f'{n} sorties'}{sites}, {flown} flown"
    over = sum(x.energy_j > plan.usable_energy_j for x in plan.sorties)
    warning = (
        f"⚠ **{over} of {n} {'sortie' if n == 1 else 'sorties'} {'exceeds' if over == 1 else 'exceed'} "
        f"the usable battery** ({plan.usable_energy_j / 3600:.4g} of {s.uav.battery_wh:g} Wh): "
        "see the Mission tab"
    )
    return plan.energy_j, route, warning if over else None


def ground_tour_length(s: Snapshot) -> float:
    """The best route's tour length over the ground: ``Snapshot.best_tour_length`` is the planning length in
    a wind (``core.model.wind``), what its energy is priced from, not what a person sees flown."""
    if s.scenario.air is None:
        return float(s.best_tour_length)
    return float(s.scenario.ground_tour_length(s.best_heads, s.best_order))


def comparison_markdown(
    snapshot: Snapshot | None, baseline: CentralBaseline | None, baseline_error: str | None = None
) -> str:
    """Central-sink route vs the game's best route: energies, saving, sinks moved per cluster."""
    if snapshot is None:
        return "…"
    s = snapshot
    metric = s.scenario.distance == "euclidean"
    game_j = s.best_energy_j
    if baseline is None:
        central = "error: " + baseline_error if baseline_error else "computing…"
        saving = "–"
        central_len = "–"
    else:
        central_j = baseline_energy_j(s, baseline)  # over its sorties, as the game's
        central = format_energy(central_j)
        central_len = format_length(s.scenario.ground_tour_length(baseline.heads, baseline.order), metric)
        saving = f"**{energy_conserving_percent(central_j, game_j):+.2f} %**"
    offsets = sink_offsets_m(s.scenario, s.best_heads)
    moved = s.best_heads != s.scenario.central_nodes
    unit = "m" if metric else "units"
    rows = []
    for k in range(s.scenario.num_clusters):
        where = f"moved {offsets[k]:,.0f} {unit} off its central node" if moved[k] else "at its central node"
        rows.append(
            f"| C{int(s.scenario.cluster_ids[k])} | {int(s.scenario.node_ids[s.best_heads[k]])} | {where} |"
        )
    method = f" ({baseline.method})" if baseline is not None else ""
    return "\n".join(
        [
            "| | Central sinks | Game's sinks |",
            "|:--|--:|--:|",
            f"| Energy E_total | {central} | **{format_energy(game_j)}** |",
            f"| Tour length | {central_len} | {format_length(ground_tour_length(s), metric)} |",
            "",
            f"Energy saving of the game's best route: {saving}",
            "",
            f"Central-sink route: the best tour through every cluster's central node{method}; same UAV and "
            "height. The game's side is its **best route so far**: the blue route every tab's scene draws "
            "(a tab may add the partners' current route, thin, in its View tab).",
            "",
            f"**{int(moved.sum())} of {len(moved)}** clusters moved their sink off the central node:",
            "",
            "| Cluster | Sink node | Where |",
            "|:--|:-:|:--|",
            *rows,
        ]
    )


def runs_markdown(runs: list[RunInfo]) -> str:
    """The Runs tab's table: name, status, epochs, best energy and last write of each run, newest first."""
    if not runs:
        return "No runs recorded yet."
    rows = [
        f"| {r.name} | {r.status} | {r.epochs} | {format_energy(r.best_energy_j)} | "
        f"{time.strftime('%m-%d %H:%M:%S', time.localtime(r.modified))} |"
        for r in runs
    ]
    return "\n".join(["| Run | Status | Epochs | Best energy | Modified |", "|:--|:--|--:|--:|:--|", *rows])


LEGEND = (
    '<span style="color:#1f5ad2">━━</span> the game\'s best route so far at height h (the one compared), '
    "with drop lines to its sinks<br/>\n"
    '<span style="color:#8cb4f0">━</span> the partners\' current route (if the tab draws it)<br/>\n'
    '<span style="color:#7d7d7d">━━</span> central-sink route<br/>\n'
    '<span style="color:#e1143c">◆</span> sink moved off its central node (red line: how far) · '
    '<span style="color:#282828">◆</span> sink at its central node<br/>\n'
    '<span style="color:#6e6e6e">◯</span> the cluster\'s central node · '
    "● sensors, coloured by cluster, with their outline<br/>\n"
    "■ base station, the quadrotor waiting above it (the View tab can fly it) · {grid} · "
    "heights drawn × the View tab's exaggeration (default 3)\n"
)
"""The View tab's legend; ``{grid}`` is filled in by ``legend_markdown`` for the deployment drawn."""


def _grid_size(size: float, metric: bool) -> str:
    if not metric:
        return f"{size:g} units"
    return f"{size / 1000:g} km" if size >= 1000 else f"{size:g} m"


def legend_markdown(cell: float, metric: bool = True) -> str:
    """The legend with the grid as drawn for the deployment on screen: ``cell`` (metres, or the instance's
    units when not ``metric``) a cell, two cells a section (``SceneView._draw_ground``)."""
    grid = f"grid: {_grid_size(cell, metric)} cells, {_grid_size(2 * cell, metric)} sections"
    return LEGEND.replace("{grid}", grid)
