"""Pure texts of the sensors' ledger and of the sorties (no viser): the panels show what these return.

``ledger_markdown`` puts the UAV's and the sensors' side of limbic vs central next to each other (the
numbers are ``core.routing.ledger``'s); ``sorties_markdown`` lists the best route's sorties as the result and
the exports have them, each named by the colour the scene draws it in (``dashboard.scene.sortie_color``).
"""

from __future__ import annotations

import math

import numpy as np

from core.game.events import Snapshot
from core.model.radio import SinkCandidates
from core.model.sorties import ClusterReach
from core.results import RouteResult
from core.routing.ledger import Ledger
from dashboard.scene import sortie_color
from dashboard.texts import format_energy


def _signed_energy(j: float) -> str:
    return ("+" if j > 0 else "−" if j < 0 else "±") + format_energy(abs(j))


def ledger_markdown(book: Ledger | None, waiting: str = "computing…") -> str:
    """The two ledgers side by side: UAV energy, sensors' energy per round, lifetime, reach."""
    if book is None:
        return f"**Both ledgers:** {waiting}"
    g, c = book.game, book.central
    rng = "none (the paper)" if book.radio_range_m is None else f"{book.radio_range_m:g} m"
    saved = book.uav_saved_j
    added = book.sensor_added_j
    life = book.lifetime_change_rounds
    return "\n".join(
        [
            f"**Both ledgers** (radio range {rng}, sensor weight W = {book.sensor_weight:g})",
            "",
            "| | Central | Game's sinks | Game − central |",
            "|:--|--:|--:|--:|",
            f"| UAV energy | {format_energy(c.uav_j)} | {format_energy(g.uav_j)} | "
            f"**{_signed_energy(-saved)}** |",
            f"| Sorties | {c.sorties} | {g.sorties} | |",
            f"| Sensors per collection round | {format_energy(c.sensor_j)} | {format_energy(g.sensor_j)} | "
            f"**{_signed_energy(added)}** |",
            f"| Lifetime (collection rounds) | {c.lifetime_rounds:,} | {g.lifetime_rounds:,} | "
            f"**{life:+,}** |",
            f"| Farthest member (m) | {c.reach_m:,.0f} | {g.reach_m:,.0f} | |",
            "",
            (
                f"The game's sinks save the UAV {format_energy(saved)} ({book.uav_saved_percent:.1f} %)"
                if saved >= 0
                else f"The game's sinks cost the UAV {format_energy(-saved)} more "
                f"({-book.uav_saved_percent:.1f} %)"
            )
            + f" and {'cost' if added >= 0 else 'save'} the sensors {format_energy(abs(added))} "
            "per collection round "
            f"({abs(book.sensor_added_percent):.0f} %); the network lives "
            + (f"{abs(life):,} collection rounds {'longer' if life > 0 else 'less'}" if life else "as long")
            + " (until the first sensor's 27 kJ are spent).",
        ]
    )


def cluster_ranges_m(candidates: SinkCandidates, scenario) -> list[int]:
    """The radio range (m, rounded up) each cluster needs for one sink candidate: a node that reaches all
    its members."""
    return [math.ceil(float(candidates.reach_m[members].min())) for members in scenario.members]


def radio_range_refusal(candidates: SinkCandidates, scenario) -> str:
    """Why a radio range is refused, in one line: the clusters it leaves without a sink candidate, the
    range each needs, and the smallest range that gives every cluster one."""
    ranges = cluster_ranges_m(candidates, scenario)
    need = [f"{int(scenario.cluster_ids[c])} (needs {ranges[c]} m)" for c in candidates.uncovered]
    return (
        f"Radio range {candidates.radio_range_m:g} m leaves {len(need)} cluster(s) without a sink candidate "
        f"(no node reaches all its members): {', '.join(need)}; the smallest range that gives every cluster "
        f"a candidate is {max(ranges)} m"
    )


def radio_range_named(radio_range_m: float | None) -> str:
    """A radio range as the messages name it: "Radio range 500 m", or "No radio range"."""
    return "No radio range" if radio_range_m is None else f"Radio range {radio_range_m:g} m"


def radio_range_question(snapshot: Snapshot | None, what: str) -> str | None:
    """What a new radio range (``what``: ``radio_range_named``) would discard, asked before it is applied;
    None when the game has nothing to lose (not started)."""
    if snapshot is None or not (snapshot.done or snapshot.epoch > 0):
        return None
    best = format_energy(snapshot.best_energy_j)
    lost = (
        f"the finished result (best {best})"
        if snapshot.done
        else f"the game in progress (epoch {snapshot.epoch:,}, best {best})"
    )
    return (
        f"{what} starts a new game and discards {lost}: press Enter again in the field or "
        "click Confirm to go on; type another value to cancel."
    )


def radio_range_applied(what: str, candidates: int, sensors: int, training: bool) -> str:
    """What a radio range applied did: the sink candidates it leaves and the new game's state."""
    game = "a new game started and trains" if training else "a new game is ready: press Start"
    return f"{what}: {candidates} of {sensors} nodes are sink candidates; {game}."


def reach_markdown(reach: ClusterReach | None, scenario) -> str:
    """Every cluster the base (and its launch sites) cannot reach on the usable battery, each with the energy
    its cheapest sortie needs, and the battery that reaches them all ('' when every cluster is in reach).
    Its own paragraph: the Mission tab shows it whole, wrapped."""
    if reach is None or not reach.out_of_reach:
        return ""
    far = sorted(reach.out_of_reach, key=lambda c: -reach.need_j[c])
    shown = ", ".join(
        f"{int(scenario.cluster_ids[c])} "
        + (f"({reach.need_j[c] / 3600:.0f} Wh)" if np.isfinite(reach.need_j[c]) else "(no sink candidate)")
        for c in far
    )
    sites = "the base" if reach.sites == 1 else f"the base and its {reach.sites - 1} launch site(s)"
    usable = f"{reach.usable_energy_j / 3600:.1f} Wh"
    lead = (
        f"**{len(far)} cluster(s) out of reach** from {sites} on {usable} usable, even alone out and back "
        f"from their best sink: {shown}."
    )
    if not np.isfinite(reach.min_battery_wh):
        return lead + " A cluster without a sink candidate cannot be served (Limbic vs central: Radio range)."
    battery = f"{np.ceil(reach.min_battery_wh):.0f} Wh"
    return (
        f"{lead} Every cluster is in reach with a battery of at least **{battery}** at "
        f"{reach.reserve_percent:g} % reserve (UAV tab: Battery (Wh)), or from launch sites (load a scenario "
        "with them: `python -m core import ... --launch-sites auto`)."
    )


def sorties_markdown(result: RouteResult, reach: str = "") -> str:
    """The best route's sorties: colour, UAV, sinks, length, energy and battery used, a sortie over the
    usable battery marked in its row ("⚠ 85 % (over 80 %)") and counted in the heading; ``reach``
    (``reach_markdown``) follows an over-battery route's warning as a paragraph of its own."""
    uav = result.uav
    n = len(result.sorties)
    over = [s.energy_j > uav.usable_energy_j for s in result.sorties]
    usable = 100 - uav.reserve_percent
    head = (
        f"**Best route: {n} sort{'ie' if n == 1 else 'ies'}"
        + (f", {sum(over)} over the battery" if any(over) else "")
        + f"** ({uav.battery_wh:g} Wh battery, {usable:g} % usable"
        + (f", {result.uavs} UAVs, {result.objective}" if result.uavs > 1 else "")
        + ")"
    )
    sited = any(s.site for s in result.sorties)
    rows = [
        "| # | colour | UAV | " + ("from | " if sited else "") + "sinks | length | energy | battery |",
        "|--:|:--|--:|" + (":--|" if sited else "") + "--:|--:|--:|--:|",
    ]
    for i, (s, too_much) in enumerate(zip(result.sorties, over)):
        used = f"{100 * s.battery_used:.0f} %"
        where = ("base | " if s.site == 0 else f"site {s.site} | ") if sited else ""
        rows.append(
            f"| {i + 1} | {sortie_color(i)[0]} | {s.uav + 1} | {where}{len(s.tour)} | "
            f"{s.length_m / 1000:,.2f} km | {format_energy(s.energy_j)} | "
            + (f"**⚠ {used} (over {usable:g} %)** |" if too_much else f"{used} |")
        )
    tail = (
        "Every sortie fits the usable battery."
        if result.feasible
        else f"⚠ **{sum(over)} of {n} sorties need more than the usable battery** "
        f"({uav.usable_energy_j / 3600:.1f} Wh; a sink out of reach): export refuses the route."
    )
    return "\n".join(
        [
            head,
            "",
            *rows,
            "",
            f"Total {format_energy(result.energy_j)}. {tail}",
            *(["", reach] if reach else []),
        ]
    )


def _wh(j: float) -> str:
    return f"{j / 3600:,.1f} Wh"


def way_home_markdown(routes, scenario) -> str:
    """The way home of each sortie (``core.missions.homing``): one row per sortie at the sink where the
    margin is least (what is left there on arrival, the energy of the straight way back with the descent,
    and the margin), and what is left on landing; a sortie with a sink out of reach is marked with its point
    of no return; then ``homing_line``'s sentence. '' without a base station (a cycle has no home)."""
    from core.missions.routes import homing_line

    homed = [r for r in routes if r.homing is not None]
    if not homed:
        return ""
    rows = [
        "| # | colour | least margin at | left on arrival | energy home | margin | left on landing |",
        "|--:|:--|:--|--:|--:|--:|--:|",
    ]
    for r in homed:
        h = r.homing
        bad = h.first_out_of_reach()
        k = int(np.argmin(h.margin_j)) if bad is None else bad
        sink = f"sink {k + 1} (C{int(scenario.cluster_ids[r.clusters[k]])})"
        if h.point_of_no_return is not None:
            p = h.point_of_no_return
            before = "before sink 1" if p < 0 else f"at sink {p + 1}"
            sink = f"**⚠ {sink}: out of reach; point of no return {before}**"
        rows.append(
            f"| {r.sortie + 1} | {sortie_color(r.sortie)[0]} | {sink} | {_wh(float(h.left_j[k]))} | "
            f"{_wh(float(h.return_j[k]))} | {_wh(float(h.margin_j[k]))} | "
            f"{_wh(h.landing_left_j)} |"
        )
    line = homing_line(routes)
    return "\n".join(
        [
            "**The way home** (usable battery; the straight leg back to the site, in the wind, with the "
            "descent):",
            "",
            *rows,
            "",
            line[:1].upper() + line[1:] + ".",
        ]
    )
