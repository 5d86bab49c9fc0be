"""The result of one solve: a typed, frozen ``RouteResult`` and its JSON document.

One route (a sink per cluster, visited in an order) with what found it. ``to_dict()`` is the document the
CLI writes (``solve --out``), a recorded run keeps as ``best.json``, the experiments store and the exporters
read; ``from_dict`` reads one back and names the first missing or ill-typed field in a one-line
``ValueError``; ``check_against`` checks its route and sorties against a scenario (``check_route`` and
``check_sorties`` check a document's, as the exporters read it). Build one from a route (``from_route``), a
game (``from_game``) or a snapshot of one (``from_snapshot``, what the dashboard exports).

The document, in key order::

    instance, algo, seed        what was solved, and how
    heads                       K node ids (``Scenario.node_ids``), one per cluster in the scenario's order
    cluster_ids                 the K cluster ids, in that order
    order                       the cluster ids in visiting order
    tour                        the heads' node ids in visiting order (closed implicitly; with a base
                                station the UAV starts and ends at the base, which is not listed)
    tour_length                 horizontal, in the instance's distance convention
    flight_length_m, energy_j       energy_j: the UAV's energy over all sorties (eq 1 per sortie)
    sorties                     the battery-feasible flights, each from its site (the base or a launch
                                site) and back, in flying order (one entry for a route one battery
                                flies): each {tour (node ids), uav (0-based),
                                length_m, energy_j, time_s, battery_used (fraction of the full battery),
                                site (where it takes off and lands: 0 the base station, i launch site i of
                                the scenario's ``launch_sites``)}; their tours one after the other are
                                ``tour``
    feasible                    every sortie fits the usable battery (battery less reserve)
    uavs, objective             how the sorties were planned (M UAVs; "energy" or "makespan")
    sensor_weight, sensor_energy_j, cost_j   metric instances only: the weight W, the sensors' radio
                                energy of one collection round with these sinks, and energy_j + W x that
    wall_s, epochs
    chp_epochs ... chp_network  the training figures (``Training``), for a game's result only
    equilibrium                 a Nash equilibrium was reached (at least once)
    run_dir, history            a recorded run's folder; the per-epoch history (both optional)
    uav                         the ``UavParams`` fields
    scenario                    the Scenario's ``to_dict()`` document (null for an explicit-distance instance)
    run                         the run's name (``best.json`` of a recorded run only)
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.algorithms import algorithm
from core.game.events import Snapshot, route_energy
from core.model.params import UavParams
from core.model.scenario import Scenario
from core.model.sorties import OBJECTIVES, SortieCost, sites_phrase, split_route


@dataclass(frozen=True)
class Training:
    """How a game found its route (the figures a game's result carries besides the route)."""

    chp_epochs: int
    nop_epochs: int
    rounds: int
    equilibria: int
    """Nash equilibria reached (more than one only when the game plays on from perturbed ones)."""
    env_steps: int
    train_wall_s: float
    """Training time (s), pauses excluded."""
    local_search: bool
    restart_at_equilibrium: bool
    learning_rate_nop: float
    learning_rate_chp: float | None
    """None: no CHP plays (the baselines)."""
    chp_network: str | None = "paper"
    """The CHP's network (``GameParams.chp_network``: "paper" or "map", Model note 35); None: no CHP plays.
    A document without it is read as "paper"."""


_TRAINING_TYPES = {
    "chp_epochs": int,
    "nop_epochs": int,
    "rounds": int,
    "equilibria": int,
    "env_steps": int,
    "train_wall_s": float,
    "local_search": bool,
    "restart_at_equilibrium": bool,
    "learning_rate_nop": float,
    "learning_rate_chp": (float, None),
}


@dataclass(frozen=True, kw_only=True)
class SortieRecord(SortieCost):
    """One sortie of a result: the sinks it visits (node ids, in order) and its ``SortieCost`` fields."""

    tour: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        """Its entry in the result document: ``tour``, then the ``SortieCost`` fields in their order."""
        return {"tour": list(self.tour)} | {
            f.name: getattr(self, f.name) for f in dataclasses.fields(SortieCost)
        }


@dataclass(frozen=True)
class RouteResult:
    """One route and what found it (see the module docstring for the document)."""

    instance: str
    algo: str
    seed: int
    heads: tuple[int, ...]
    """Node ids of each cluster's sink, in the scenario's cluster order."""
    cluster_ids: tuple[int, ...] | None
    order: tuple[int, ...]
    """Cluster ids in visiting order."""
    tour: tuple[int, ...]
    """The sinks' node ids in visiting order."""
    tour_length: float
    flight_length_m: float
    energy_j: float
    uav: UavParams
    scenario: dict[str, Any] | None
    """The scenario document (``Scenario.to_dict()``); None for an explicit-distance instance."""
    wall_s: float = 0.0
    epochs: int = 0
    equilibrium: bool = False
    training: Training | None = None
    run_dir: str | None = None
    history: dict[str, list[float]] | None = None
    run: str | None = None
    sorties: tuple[SortieRecord, ...] | None = None
    """None only for documents written before sorties existed."""
    feasible: bool | None = None
    uavs: int = 1
    objective: str = "energy"
    sensor_weight: float = 0.0
    """The sensor weight W the route was priced with (0: the paper's objective, the UAV's energy alone)."""
    sensor_energy_j: float | None = None
    """The sensors' radio energy of one collection round with these sinks (members -> sink, the sink's
    aggregation; ``core.model.radio``); None for a non-metric instance (GTSPLIB) or an older document."""
    cost_j: float | None = None
    """``energy_j`` + W x ``sensor_energy_j``: the cost the energy objective minimises (Model note 20)."""

    @property
    def sensor_line(self) -> str:
        """The sensors' side in words ("" when unknown): their energy per round, and the cost with W > 0."""
        if self.sensor_energy_j is None:
            return ""
        text = f"sensors {self.sensor_energy_j:,.0f} J per collection round"
        if self.sensor_weight > 0 and self.cost_j is not None:
            text += f", cost {self.cost_j:,.0f} J (UAV + {self.sensor_weight:g} x sensors)"
        return text

    @property
    def battery_line(self) -> str:
        """How much battery the flights use, in words ("1 sortie, 74 % of a 130 Wh battery (limit 80 %)")."""
        if not self.sorties:
            return "sorties unknown"
        used = ", ".join(f"{100 * s.battery_used:.0f}" for s in self.sorties)
        noun = "sortie" if len(self.sorties) == 1 else "sorties"
        fleet = len({s.uav for s in self.sorties})
        flown = f" by {fleet} UAVs" if fleet > 1 else ""
        flown += sites_phrase(s.site for s in self.sorties)
        over = "" if self.feasible else "; OVER THE USABLE BATTERY"
        return (
            f"{len(self.sorties)} {noun}{flown}, {used} % of a {self.uav.battery_wh:g} Wh battery "
            f"(limit {100 - self.uav.reserve_percent:g} %){over}"
        )

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_route(
        cls,
        scenario: Scenario,
        uav: UavParams,
        algo: str,
        seed: int,
        heads: np.ndarray,
        order: np.ndarray,
        tour_length: float,
        *,
        instance: str = "",
        wall_s: float = 0.0,
        epochs: int = 0,
        equilibrium: bool = False,
        training: Training | None = None,
        uavs: int = 1,
        objective: str = "energy",
        sensor_weight: float = 0.0,
    ) -> RouteResult:
        """The result of a route: (K,) ``heads`` (node indices) visited in ``order`` (cluster indices).

        Its sorties are the exact optimal split of the order for the battery (``core.model.sorties``). On a
        metric instance it also says what the sensors pay per round with these sinks, and the cost with the
        sensor weight.
        """
        ids, cids = scenario.node_ids, scenario.cluster_ids
        heads = np.asarray(heads, dtype=np.int64)
        order = np.asarray(order, dtype=np.int64)
        plan = split_route(scenario, heads, order, uav, uavs=uavs, objective=objective)
        one_flight = float(route_energy(scenario, uav, tour_length))
        single = len(plan.sorties) == 1 and plan.sorties[0].site == 0
        sorties = tuple(
            SortieRecord(
                tour=tuple(int(ids[h]) for h in heads[order[x.start : x.stop]]),
                uav=x.uav,
                length_m=float(x.length_m),
                energy_j=one_flight if single else float(x.energy_j),
                time_s=float(x.time_s),
                battery_used=(one_flight if single else float(x.energy_j)) / uav.battery_j,
                site=int(x.site),
            )
            for x in plan.sorties
        )
        return cls(
            instance=instance or scenario.name,
            algo=algo,
            seed=int(seed),
            heads=tuple(int(ids[h]) for h in heads),
            cluster_ids=tuple(int(c) for c in cids),
            order=tuple(int(cids[c]) for c in order),
            tour=tuple(int(ids[h]) for h in heads[order]),
            tour_length=float(
                tour_length if scenario.air is None else scenario.ground_tour_length(heads, order)
            ),
            flight_length_m=float(scenario.ground_flight_length(heads, order)),
            energy_j=one_flight if single else float(plan.energy_j),
            uav=uav,
            scenario=None if scenario.distance == "explicit" else scenario.to_dict(),
            wall_s=float(wall_s),
            epochs=int(epochs),
            equilibrium=bool(equilibrium),
            training=training,
            sorties=sorties,
            feasible=all(x.energy_j <= uav.usable_energy_j for x in sorties),
            uavs=int(uavs),
            objective=str(objective),
            **_sensor_fields(
                scenario,
                uav,
                heads,
                one_flight if single else float(plan.energy_j),
                sensor_weight,
            ),
        )

    @classmethod
    def from_game(cls, game, *, instance: str = "", wall_s: float | None = None) -> RouteResult:
        """The best route a ``StackelbergGame`` has found so far (``wall_s``: default its training time)."""
        return cls.from_snapshot(game.snapshot(), instance=instance, wall_s=wall_s)

    @classmethod
    def from_snapshot(cls, snap: Snapshot, *, instance: str = "", wall_s: float | None = None) -> RouteResult:
        """The best route of the game a ``Snapshot`` shows: what ``from_game`` gives for that game then."""
        plays_chp = algorithm(snap.algo).plays_chp
        training = Training(
            chp_epochs=snap.chp_epochs,
            nop_epochs=snap.nop_epochs,
            rounds=snap.round + (0 if snap.done else 1),
            equilibria=snap.equilibria,
            env_steps=snap.env_steps,
            train_wall_s=snap.wall_s,
            local_search=snap.params.local_search,
            restart_at_equilibrium=snap.params.restart_at_equilibrium,
            learning_rate_nop=snap.learning_rate_nop,
            learning_rate_chp=snap.learning_rate_chp if plays_chp else None,
            chp_network=snap.params.chp_network if plays_chp else None,
        )
        return cls.from_route(
            snap.scenario,
            snap.uav,
            snap.algo,
            snap.seed,
            snap.best_heads,
            snap.best_order,
            snap.best_tour_length,
            instance=instance,
            wall_s=snap.wall_s if wall_s is None else wall_s,
            epochs=snap.epoch,
            equilibrium=snap.equilibrium,
            training=training,
            uavs=snap.params.uavs,
            objective=snap.params.objective,
            sensor_weight=snap.params.sensor_weight,
        )

    def with_run(self, *, run_dir: str | None = None, run: str | None = None) -> RouteResult:
        """This result marked as a recorded run's (``run_dir`` for solve, ``run`` for best.json)."""
        return dataclasses.replace(self, run_dir=run_dir, run=run)

    # ------------------------------------------------------------------ the document

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (see the module docstring)."""
        doc: dict[str, Any] = {
            "instance": self.instance,
            "algo": self.algo,
            "seed": self.seed,
            "heads": list(self.heads),
        }
        if self.cluster_ids is not None:
            doc["cluster_ids"] = list(self.cluster_ids)
        doc.update(
            order=list(self.order),
            tour=list(self.tour),
            tour_length=self.tour_length,
            flight_length_m=self.flight_length_m,
            energy_j=self.energy_j,
        )
        if self.sorties is not None:
            doc.update(
                sorties=[x.to_dict() for x in self.sorties],
                feasible=self.feasible,
                uavs=self.uavs,
                objective=self.objective,
            )
        if self.sensor_energy_j is not None:
            doc.update(
                sensor_weight=self.sensor_weight, sensor_energy_j=self.sensor_energy_j, cost_j=self.cost_j
            )
        doc.update(
            wall_s=self.wall_s,
            epochs=self.epochs,
        )
        if self.training is None:
            doc["equilibrium"] = self.equilibrium
        else:
            t = dataclasses.asdict(self.training)
            doc.update(
                chp_epochs=t.pop("chp_epochs"),
                nop_epochs=t.pop("nop_epochs"),
                rounds=t.pop("rounds"),
                equilibrium=self.equilibrium,
                **t,
            )
        if self.run_dir is not None:
            doc["run_dir"] = self.run_dir
        if self.history is not None:
            doc["history"] = self.history
        doc["uav"] = dataclasses.asdict(self.uav)
        doc["scenario"] = self.scenario
        if self.run is not None:
            doc["run"] = self.run
        return doc

    @classmethod
    def from_dict(cls, doc: Any, source: str = "result") -> RouteResult:
        """Read a result document. Raises ``ValueError`` in one line naming the first missing or bad field.

        ``order`` may be missing (older documents): it is then read from ``tour`` and ``heads``. Whether the
        route fits its scenario is ``check_against``.
        """
        if not isinstance(doc, dict):
            raise ValueError(f"{source}: a result must be a JSON object")
        missing = [key for key in _REQUIRED if key not in doc]
        if missing:
            raise ValueError(f"{source}: not a solver result: no '{missing[0]}'")
        get = _Reader(doc, source)
        heads = get.ids("heads")
        tour = get.ids("tour")
        cluster_ids = get.ids("cluster_ids", optional=True)
        if "order" in doc:
            order = get.ids("order")
        elif cluster_ids is not None and len(heads) == len(cluster_ids) and set(tour) <= set(heads):
            by_head = dict(zip(heads, cluster_ids))
            order = tuple(by_head[h] for h in tour)
        else:
            order = ()
        training = None
        if any(key in doc for key in _TRAINING_TYPES):
            training = Training(
                **{key: get.value(key, kind) for key, kind in _TRAINING_TYPES.items()},
                chp_network=get.value("chp_network", (str, None), "paper"),
            )
        scenario = doc["scenario"]
        if scenario is not None and not isinstance(scenario, dict):
            raise ValueError(f"{source}: 'scenario' must be an object or null, got {_show(scenario)}")
        sorties, feasible = None, None
        if doc.get("sorties") is not None:
            sorties = _sorties(doc["sorties"], source)
            feasible = get.value("feasible", bool)
        uavs = get.value("uavs", int, 1)
        objective = get.value("objective", str, "energy")
        if uavs < 1 or objective not in OBJECTIVES:
            raise ValueError(f"{source}: 'uavs' must be >= 1 and 'objective' one of {', '.join(OBJECTIVES)}")
        sensor_weight = get.value("sensor_weight", float, 0.0)
        sensor_energy_j = get.value("sensor_energy_j", (float, None), None)
        cost_j = get.value("cost_j", (float, None), None)
        history = doc.get("history")
        if history is not None and not isinstance(history, dict):
            raise ValueError(f"{source}: 'history' must be an object of columns, got {_show(history)}")
        return cls(
            instance=get.value("instance", str),
            algo=get.value("algo", str),
            seed=get.value("seed", int),
            heads=heads,
            cluster_ids=cluster_ids,
            order=order,
            tour=tour,
            tour_length=get.value("tour_length", float),
            flight_length_m=get.value("flight_length_m", float),
            energy_j=get.value("energy_j", float),
            uav=uav_from_dict(doc["uav"], source),
            scenario=scenario,
            wall_s=get.value("wall_s", float, 0.0),
            epochs=get.value("epochs", int, 0),
            equilibrium=get.value("equilibrium", bool, False),
            training=training,
            run_dir=get.value("run_dir", (str, None), None),
            history=history,
            run=get.value("run", (str, None), None),
            sorties=sorties,
            feasible=feasible,
            uavs=uavs,
            objective=objective,
            sensor_weight=sensor_weight,
            sensor_energy_j=sensor_energy_j,
            cost_j=cost_j,
        )

    def check_against(self, scenario: Scenario, source: str = "result") -> tuple[np.ndarray, np.ndarray]:
        """(heads, order) of this result's route in ``scenario``: node indices (K,), visiting order (K,).

        Checks the route (``check_route``) and its sorties, if any (``check_sorties``); raises ``ValueError``
        in one line, prefixed with ``source``, naming the first inconsistency.
        """
        doc = self.to_dict()
        heads, order = check_route(doc, scenario, source)
        check_sorties(doc, scenario, source)
        return heads, order


# ------------------------------------------------------------------------------------ against a scenario


def check_route(doc: Any, scenario: Scenario, source: str = "result") -> tuple[np.ndarray, np.ndarray]:
    """(heads, order) of a result document in its scenario: node indices (K,) and the visiting order (K,).

    Raises ``ValueError`` in one line, prefixed with ``source``, naming the first inconsistency (a head
    outside its cluster, a tour that is not a permutation of the heads, cluster ids that differ from the
    scenario's). Only ``heads``, ``tour`` and ``cluster_ids`` are read.
    """
    if not isinstance(doc, dict):
        raise ValueError(f"{source}: a result must be a JSON object")
    k = scenario.num_clusters
    if doc.get("cluster_ids") is not None and doc["cluster_ids"] != [int(c) for c in scenario.cluster_ids]:
        raise ValueError(f"{source}: 'cluster_ids' differ from the clusters of its scenario")
    index = {int(node_id): i for i, node_id in enumerate(scenario.node_ids)}
    heads_ids = _node_id_list(doc, "heads", k, source)
    heads = np.empty(k, dtype=np.int64)
    for c, node_id in enumerate(heads_ids):
        if node_id not in index:
            raise ValueError(
                f"{source}: head {node_id} of cluster {int(scenario.cluster_ids[c])} is not a sensor of the "
                "scenario"
            )
        if scenario.cluster[index[node_id]] != c:
            raise ValueError(
                f"{source}: head {node_id} is not in cluster {int(scenario.cluster_ids[c])} "
                "(heads follow the scenario's cluster order)"
            )
        heads[c] = index[node_id]
    tour = _node_id_list(doc, "tour", k, source)
    position = {node_id: c for c, node_id in enumerate(heads_ids)}
    seen: set[int] = set()
    order = np.empty(k, dtype=np.int64)
    for i, node_id in enumerate(tour):
        if node_id not in position:
            raise ValueError(f"{source}: tour visits node {node_id}, which is not one of the heads")
        if node_id in seen:
            raise ValueError(f"{source}: tour visits node {node_id} twice")
        seen.add(node_id)
        order[i] = position[node_id]
    return heads, order


def check_sorties(
    doc: dict, scenario: Scenario, source: str = "result"
) -> list[tuple[int, int, int, int]] | None:
    """(start, stop, uav, site) over the visiting order of each of a result document's own sorties (None
    when it has none), checked against its ``tour`` and its scenario's sites.

    Raises ``ValueError`` in one line, prefixed with ``source``, naming the first problem: a sortie without
    a tour, a UAV below 0, a site the scenario lacks, tours that are not the result's ``tour`` one after the
    other, several sorties without a base station. Only ``sorties`` (their ``tour``, ``uav``, ``site``) and
    ``tour`` are read.
    """
    if doc.get("sorties") is None:
        return None
    sorties = doc["sorties"]
    if not isinstance(sorties, list) or not sorties:
        raise ValueError(f"{source}: 'sorties' must be a non-empty list")
    bounds, at = [], 0
    for i, item in enumerate(sorties):
        tour = item.get("tour") if isinstance(item, dict) else None
        if not isinstance(tour, list) or not tour:
            raise ValueError(f"{source}: sorties[{i}] needs a non-empty 'tour' of node ids")
        u = item.get("uav", 0)
        if not isinstance(u, int) or isinstance(u, bool) or u < 0:
            raise ValueError(f"{source}: sorties[{i}].uav must be an integer >= 0, got {u!r}")
        site = item.get("site", 0)
        if not isinstance(site, int) or isinstance(site, bool) or not 0 <= site < max(1, scenario.num_sites):
            allowed = (
                f"0 (the base) or a launch site 1..{scenario.num_sites - 1} of its scenario"
                if scenario.num_sites > 1
                else "0 (the base; its scenario has no launch sites)"
            )
            raise ValueError(f"{source}: sorties[{i}].site must be {allowed}, got {site!r}")
        bounds.append((at, at + len(tour), u, site))
        at += len(tour)
    if [node for item in sorties for node in item["tour"]] != doc["tour"]:
        raise ValueError(f"{source}: the sorties' tours, one after the other, must be the result's 'tour'")
    if not scenario.has_base and len(bounds) > 1:
        raise ValueError(f"{source}: a scenario without a base station cannot be flown in several sorties")
    return bounds


def _node_id_list(doc: dict, key: str, k: int, source: str) -> list[int]:
    value = doc.get(key)
    if (
        not isinstance(value, list)
        or len(value) != k
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise ValueError(
            f"{source}: '{key}' must be a list of K={k} integer node ids, got {json.dumps(value)[:60]}"
        )
    return value


def _sensor_fields(
    scenario: Scenario,
    uav: UavParams,
    heads: np.ndarray,
    energy_j: float,
    sensor_weight: float,
) -> dict[str, Any]:
    """``sensor_weight``, ``sensor_energy_j`` and ``cost_j`` of a route on a metric instance (else none);
    the sensors' energy is the game's (``RouteObjective.sensor_energy``, the default radio)."""
    if scenario.distance != "euclidean":  # GTSPLIB's coordinates are not metres: no radio model there
        return {}
    from core.model.radio import RadioParams, sink_costs

    sensors = float(sink_costs(scenario, uav, RadioParams())[np.asarray(heads, dtype=np.int64)].sum())
    return {
        "sensor_weight": float(sensor_weight),
        "sensor_energy_j": sensors,
        "cost_j": float(energy_j) + float(sensor_weight) * sensors,
    }


def _sorties(value: Any, source: str) -> tuple[SortieRecord, ...]:
    """The ``sorties`` list of a document, each entry checked (one-line ``ValueError``)."""
    if not isinstance(value, list) or not value:
        raise ValueError(f"{source}: 'sorties' must be a non-empty list, got {_show(value)}")
    out = []
    for i, item in enumerate(value):
        if not isinstance(item, dict):
            raise ValueError(f"{source}: sorties[{i}] must be an object, got {_show(item)}")
        get = _Reader(item, f"{source}: sorties[{i}]")
        out.append(
            SortieRecord(
                tour=get.ids("tour"),
                uav=get.value("uav", int, 0),
                length_m=get.value("length_m", float, 0.0),
                energy_j=get.value("energy_j", float),
                time_s=get.value("time_s", float, 0.0),
                battery_used=get.value("battery_used", float),
                site=get.value("site", int, 0),
            )
        )
        if out[-1].site < 0:
            raise ValueError(f"{source}: sorties[{i}].site must be an integer >= 0, got {out[-1].site}")
    return tuple(out)


_REQUIRED = (
    "instance",
    "algo",
    "seed",
    "heads",
    "tour",
    "tour_length",
    "flight_length_m",
    "energy_j",
    "uav",
    "scenario",
)
_MISSING = object()


def uav_from_dict(doc: Any, source: str = "result") -> UavParams:
    """``UavParams`` from a result's ``uav`` object (missing fields take their defaults)."""
    if not isinstance(doc, dict):
        raise ValueError(f"{source}: 'uav' must be an object of UavParams fields")
    known = {f.name for f in dataclasses.fields(UavParams)}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ValueError(f"{source}: uav has an unknown field '{unknown[0]}'")
    try:
        return UavParams(**doc)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{source}: uav: {e}") from None


def _show(value: Any) -> str:
    try:
        return json.dumps(value)[:60]
    except (TypeError, ValueError):
        return repr(value)[:60]


class _Reader:
    """Typed access to a document's fields, each failure a one-line ``ValueError`` naming the field."""

    def __init__(self, doc: dict, source: str) -> None:
        self.doc, self.source = doc, source

    def value(self, key: str, kind: Any, default: Any = _MISSING) -> Any:
        if key not in self.doc:
            if default is _MISSING:
                raise ValueError(f"{self.source}: not a solver result: no '{key}'")
            return default
        v = self.doc[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if v is None and None in kinds:
            return None
        if bool in kinds and isinstance(v, bool):
            return v
        if int in kinds and isinstance(v, int) and not isinstance(v, bool):
            return v
        if float in kinds and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
        if str in kinds and isinstance(v, str):
            return v
        names = " or ".join("null" if k is None else _TYPE_NAMES[k] for k in kinds)
        raise ValueError(f"{self.source}: '{key}' must be {names}, got {_show(v)}")

    def ids(self, key: str, optional: bool = False) -> tuple[int, ...] | None:
        v = self.doc.get(key)
        if v is None and optional:
            return None
        if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            raise ValueError(f"{self.source}: '{key}' must be a list of integer ids, got {_show(v)}")
        return tuple(v)


_TYPE_NAMES = {bool: "true or false", int: "an integer", float: "a finite number", str: "a string"}
