"""The route a result flies, checked against its scenario: ``MissionRoute`` and how a result becomes one.

A *result* is the JSON document of a ``core.results.RouteResult`` (what ``python -m core solve ... --out
result.json`` writes; ``RouteResult.from_dict`` checks its fields):

    instance, algo, seed        what was solved, and how
    heads                       K node ids (``Scenario.node_ids``), one per cluster in the scenario's order
    cluster_ids                 the K cluster ids, in that order
    tour                        the heads' node ids in visiting order; closed implicitly. With a base station
                                the UAV starts and ends at the base, which is not listed
    tour_length, flight_length_m, energy_j, wall_s, epochs, equilibrium
    sorties                     optional: the battery-feasible flights, each {"tour": node ids, "site": 0
                                (the base) or a launch site of the scenario, ...}; their
                                tours concatenated are ``tour``. Without it the route is split here
                                (``core.model.sorties.split_route``, ``uavs`` and ``objective`` of
                                the result if given)
    uav                         the ``UavParams`` fields
    scenario                    the Scenario's ``to_dict()`` document (null for an explicit-distance instance)

``load_result`` reads and checks it (``RouteResult.from_dict``, then ``RouteResult.check_against``: the
route and its sorties against the scenario); ``route_from_result`` turns it into the whole ``MissionRoute``
and ``sorties_from_result`` into one ``MissionRoute`` per sortie (a flight from its site and back on one
battery); ``battery_line`` says how much battery they use and ``check_battery`` refuses a sortie over the
usable battery (a sink the UAV cannot reach and come back from). Lengths, energy and hold times are
recomputed from the scenario with the energy model (eqs 1-7), so they always describe the geometry the
exports (``core.missions.formats``) write beside them.

The start of the route is the base station, or the sortie's launch site (its take-off and landing point);
a scenario without one (a GTSPLIB cycle) starts at the first sink of the tour. The hold time at sink i is
its cluster's data-collection time c_i^data / r_trans (eq 6). ``require_origin`` and ``latlon_points``
give the geographic frame the flight formats need.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.missions import geo
from core.missions.homing import Homing, homing
from core.model.energy import flight_energy, hover_time, total_energy
from core.model.params import UavParams
from core.model.scenario import Scenario, ScenarioError
from core.model.sorties import sites_phrase, split_route
from core.model.wind import hover_power_in_wind, in_wind
from core.results import RouteResult, check_route, check_sorties


class ExportError(ValueError):
    """A result cannot be exported (malformed, or the format needs what the scenario lacks)."""


@dataclass(frozen=True)
class MissionRoute:
    """The route the UAV flies, in visiting order.

    Attributes:
        start_xy: (2,) take-off and landing point (m): the base station, or the first sink without one.
        has_base: whether ``start_xy`` is a base station (else the route is a cycle through the sinks).
        clusters: (K,) cluster index of each visited sink, in visiting order.
        nodes: (K,) node index (into ``Scenario.positions``) of each sink, in visiting order.
        sink_xy: (K, 2) sink positions in visiting order (m).
        hold_s: (K,) hover time at each sink: the cluster's c_i^data / r_trans (s).
        data_volume_bits: (K,) data collected at each sink (bits).
        height_m: h, the flight height (m).
        tour_length_m: horizontal length of the closed route (m).
        flight_length_m: tour length plus climb and descent 2h at the base (m).
        energy_j: E_total of eq (1) for this route (J).
        sortie: index of the sortie (0-based; 0 for a whole route).
        uav: the UAV flying it (0-based).
        battery_used: ``energy_j`` over the full battery (a fraction).
        over_battery: the route needs more than the usable battery (``UavParams.usable_energy_j``).
        site: where it takes off and lands (``Scenario.sites``: 0 the base station, i launch site i).
        homing: the battery left and the energy to come home at each sink (``core.missions.homing``);
            None without a base station.
        detours: the corners (m, 2) each leg bends at around the no-fly zones (``NoFlyZones.path``), one
            array per leg of start -> sinks -> start (the cycle through the sinks without a base); () for a
            scenario without zones.
    """

    start_xy: np.ndarray
    has_base: bool
    clusters: np.ndarray
    nodes: np.ndarray
    sink_xy: np.ndarray
    hold_s: np.ndarray
    data_volume_bits: np.ndarray
    height_m: float
    tour_length_m: float
    flight_length_m: float
    energy_j: float
    sortie: int = 0
    uav: int = 0
    battery_used: float = 0.0
    over_battery: bool = False
    site: int = 0
    homing: Homing | None = None
    detours: tuple[np.ndarray, ...] = ()

    def waypoints(self) -> list[tuple[np.ndarray, int | None]]:
        """What the UAV flies over between take-off and landing, in order: (xy, k) for sink k of the visiting
        order, (xy, None) for a corner of a detour around a no-fly zone. Without a base the first sink is the
        start, and the list ends with the detour of the leg back to it."""
        out: list[tuple[np.ndarray, int | None]] = []
        for k, xy in enumerate(self.sink_xy):
            out += [(p, None) for p in self._leg(k if self.has_base else k - 1)]
            out.append((xy, k))
        out += [(p, None) for p in self._leg(len(self.detours) - 1)]
        return out

    def _leg(self, i: int) -> np.ndarray:
        return self.detours[i] if 0 <= i < len(self.detours) else np.zeros((0, 2))

    def flown_xy(self) -> np.ndarray:
        """(M, 2) the horizontal polyline flown: start, the waypoints, start."""
        return np.vstack([self.start_xy, *[xy for xy, _ in self.waypoints()], self.start_xy])


def leg_detours(scenario: Scenario, start_xy: np.ndarray, sink_xy: np.ndarray, has_base: bool):
    """The corners of every leg of start -> sinks -> start (the cycle of the sinks without a base) around the
    scenario's no-fly zones: a tuple of (m, 2) arrays; () without zones."""
    if scenario.no_fly is None:
        return ()
    stops = np.vstack([start_xy, sink_xy, start_xy]) if has_base else np.vstack([sink_xy, sink_xy[:1]])
    return tuple(scenario.no_fly.path(p, q)[1:-1] for p, q in zip(stops[:-1], stops[1:]))


# --------------------------------------------------------------------------------------------- loading


def _fail(source: str, message: str) -> ExportError:
    return ExportError(f"{source}: {message}")


def check_result(result: Any, scenario: Scenario, source: str = "result") -> tuple[np.ndarray, np.ndarray]:
    """(heads, order) of a result against its scenario: node indices (K,) and the visiting order (K,).

    Raises ``ExportError`` naming the first inconsistency (a head outside its cluster, a tour that is not a
    permutation of the heads, cluster ids that differ from the scenario's): ``core.results.check_route``.
    """
    try:
        return check_route(result, scenario, source)
    except ValueError as e:
        raise ExportError(str(e)) from None


def load_result(path: str | Path) -> tuple[dict, Scenario, UavParams]:
    """Read and check a solver result: (the document, its Scenario, its UavParams).

    Raises ``ExportError`` in one line: unreadable, not JSON, missing keys, no scenario (an explicit-distance
    instance has no coordinates to export), bad UAV parameters, heads, tour or sorties (their tours, their
    sites) inconsistent with the scenario.
    """
    p = Path(path)
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise _fail(source, f"cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise _fail(source, "not UTF-8 text") from None
    try:
        result = json.loads(text)
    except json.JSONDecodeError as e:
        raise _fail(source, f"not valid JSON (line {e.lineno}: {e.msg})") from None
    except RecursionError:
        raise _fail(source, "not valid JSON (nested too deeply)") from None
    try:
        typed = RouteResult.from_dict(result, source)  # every field of the document, typed
    except ValueError as e:
        raise ExportError(str(e)) from None
    if result["scenario"] is None:
        raise _fail(
            source,
            "the result has no scenario (an explicit-distance instance): there are no coordinates to export",
        )
    try:
        scenario = Scenario.from_dict(result["scenario"], source=f"{source} scenario")
    except ScenarioError as e:
        raise ExportError(str(e)) from None
    try:
        typed.check_against(scenario, source)  # the route, and its sorties' tours and sites
    except ValueError as e:
        raise ExportError(str(e)) from None
    return result, scenario, typed.uav


def _mission_route(
    scenario: Scenario,
    heads: np.ndarray,
    order: np.ndarray,
    uav: UavParams,
    sortie: int = 0,
    uav_index: int = 0,
    site: int = 0,
) -> MissionRoute:
    """The route site -> heads[order] -> site (site 0 the base station; the cycle through them without a
    base), from the model."""
    if scenario.distance == "explicit":
        raise ExportError("an explicit-distance instance has no coordinates to export")
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    nodes = heads[order]
    start = scenario.sites[site] if scenario.has_base else scenario.positions[nodes[0]]
    flight = scenario.ground_flight_length(heads, order, site)
    air = in_wind(scenario, uav)  # the same scenario in still air
    if air is scenario:
        energy = float(total_energy(flight, volumes[order], uav))
    else:  # planning lengths and the hover in the wind (core.model.wind)
        planned = air.flight_length(heads, order, site)
        hold = hover_time(volumes[order], uav) * hover_power_in_wind(uav, scenario.wind)
        energy = float(flight_energy(planned, uav) + hold)
    return MissionRoute(
        start_xy=np.array(start, dtype=float),
        has_base=scenario.has_base,
        clusters=order.copy(),
        nodes=nodes,
        sink_xy=scenario.positions[nodes].copy(),
        hold_s=volumes[order] / uav.transmission_rate_bps,
        data_volume_bits=volumes[order].copy(),
        height_m=float(scenario.flight_height_m),
        tour_length_m=scenario.ground_tour_length(heads, order, site),
        flight_length_m=flight,
        energy_j=energy,
        sortie=sortie,
        uav=uav_index,
        site=site,
        battery_used=energy / uav.battery_j,
        over_battery=energy > uav.usable_energy_j,
        homing=homing(scenario, uav, nodes, order, site) if scenario.has_base else None,
        detours=leg_detours(
            scenario, np.array(start, dtype=float), scenario.positions[nodes], scenario.has_base
        ),
    )


def route_from_result(result: dict, scenario: Scenario, uav: UavParams) -> MissionRoute:
    """The whole route of a (checked) result as one flight; hold times, lengths and energy from the model."""
    heads, order = check_result(result, scenario)
    return _mission_route(scenario, heads, order, uav)


def _sortie_bounds(
    result: dict, scenario: Scenario, uav: UavParams, heads, order
) -> list[tuple[int, int, int, int]]:
    """(start, stop, uav, site) of each sortie over the visiting order: the result's own
    (``core.results.check_sorties``), or the optimal split."""
    try:
        bounds = check_sorties(result, scenario)
    except ValueError as e:
        raise ExportError(str(e)) from None
    if bounds is not None:
        return bounds
    uavs = result.get("uavs", 1)
    objective = result.get("objective", "energy")
    try:
        plan = split_route(scenario, heads, order, uav, uavs=uavs, objective=objective)
    except ValueError as e:
        raise ExportError(f"result: {e}") from None
    return [(s.start, s.stop, s.uav, s.site) for s in plan.sorties]


def sorties_from_result(result: dict, scenario: Scenario, uav: UavParams) -> list[MissionRoute]:
    """One ``MissionRoute`` per sortie of a (checked) result, each from its site (the base, or a launch site)
    and back to it."""
    heads, order = check_result(result, scenario)
    bounds = _sortie_bounds(result, scenario, uav, heads, order)
    return [
        _mission_route(scenario, heads, order[i:j], uav, n, u, site)
        for n, (i, j, u, site) in enumerate(bounds)
    ]


def battery_line(routes: list[MissionRoute], uav: UavParams) -> str:
    """How much battery the flights use, in words: "1 sortie, 74 % of a 130 Wh battery (limit 80 %)"."""
    used = ", ".join(f"{100 * r.battery_used:.0f}" for r in routes)
    noun = "sortie" if len(routes) == 1 else "sorties"
    fleet = len({r.uav for r in routes})
    flown = f" by {fleet} UAVs" if fleet > 1 else ""
    flown += sites_phrase(r.site for r in routes)
    return (
        f"{len(routes)} {noun}{flown}, {used} % of a {uav.battery_wh:g} Wh battery "
        f"(limit {100 - uav.reserve_percent:g} %)"
    )


def check_battery(routes: list[MissionRoute], uav: UavParams, scenario: Scenario | None = None) -> None:
    """``ExportError`` naming the first sortie that needs more than the usable battery, or from one of whose
    sinks the way home needs more than is left (``core.missions.homing``; clusters named by ``scenario``'s
    ids when given)."""
    for r in routes:
        if r.over_battery:
            raise ExportError(
                f"sortie {r.sortie + 1} needs {r.energy_j / 3600:.1f} Wh, more than the usable "
                f"{uav.usable_energy_j / 3600:.1f} Wh ({uav.battery_wh:g} Wh less {uav.reserve_percent:g} % "
                "reserve): a sink is out of reach and back on one battery (give --allow-over-battery to "
                "write it anyway)"
            )
        bad = None if r.homing is None else r.homing.first_out_of_reach()
        if bad is not None:
            c = int(r.clusters[bad] if scenario is None else scenario.cluster_ids[r.clusters[bad]])
            raise ExportError(
                f"sortie {r.sortie + 1}: from its sink {bad + 1} (cluster {c}) the way home needs "
                f"{r.homing.return_j[bad] / 3600:.2f} Wh, more than the "
                f"{max(r.homing.left_j[bad], 0) / 3600:.2f} Wh left of the usable battery "
                "(give --allow-over-battery to write it anyway)"
            )


def homing_line(routes: list[MissionRoute]) -> str:
    """The way home in words: "home in reach from every sink (least margin 12.3 Wh, sortie 2 sink 4)", or
    where the point of no return is; '' without a base station."""
    homed = [r for r in routes if r.homing is not None]
    if not homed:
        return ""
    for r in homed:
        if r.homing.point_of_no_return is not None:
            p = r.homing.point_of_no_return
            where = "before its first sink" if p < 0 else f"at its sink {p + 1}"
            return f"point of no return: sortie {r.sortie + 1} {where}; home is out of reach after it"
    margins = [(float(r.homing.margin_j.min()), r.sortie, int(r.homing.margin_j.argmin())) for r in homed]
    least, sortie, sink = min(margins)
    return (
        f"home in reach from every sink (least margin {least / 3600:.1f} Wh: sortie {sortie + 1} "
        f"sink {sink + 1})"
    )


# --------------------------------------------------------------------------------------------- lat/lon


def require_origin(scenario: Scenario) -> tuple[float, float]:
    """The scenario's origin (lat, lon) for a flight format; ``ExportError`` for a metric-only scenario."""
    if scenario.origin_latlon is None:
        raise ExportError(
            "a .plan needs a geo-referenced scenario (origin lat/lon); this one is metric-only "
            "- export csv or geojson instead"
        )
    return geo.check_origin(scenario.origin_latlon)


def latlon_points(xy: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """(M, 2) lat, lon (degrees) of (M, 2) local points."""
    lat, lon = geo.to_latlon(xy[:, 0], xy[:, 1], origin)
    return np.column_stack([lat, lon])
