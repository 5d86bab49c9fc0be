"""Configuration as data: small frozen dataclasses, validated once when built.

Every field carries its unit. Invalid values raise ``ValueError`` naming the field and the value, so the
CLI, the dashboard and the tests all report the same one-line message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


def _check(cond: bool, name: str, value: Any, rule: str) -> None:
    if not cond:
        raise ValueError(f"{name} must be {rule}, got {value!r}")


def _finite_positive(name: str, value: float) -> None:
    _check(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
        name,
        value,
        "a finite number > 0",
    )


def _finite_nonnegative(name: str, value: float) -> None:
    _check(
        isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
        name,
        value,
        "a finite number >= 0",
    )


def _positive_int(name: str, value: int, minimum: int = 1) -> None:
    _check(
        isinstance(value, int) and not isinstance(value, bool) and value >= minimum,
        name,
        value,
        f"an integer >= {minimum}",
    )


@dataclass(frozen=True)
class UavParams:
    """Physical parameters of the UAV, eqs (4)-(7) of the paper.

    Defaults describe a small 2 kg quadrotor carrying a radio (see docs/model-notes.md, note 3).
    """

    mass_kg: float = 2.0
    """m: take-off mass including the data-collection radio (kg)."""
    gravity: float = 9.81
    """g: gravitational acceleration (m/s^2)."""
    propeller_radius_m: float = 0.20
    """r_p: propeller radius (m)."""
    num_propellers: int = 4
    """n_p: number of propellers."""
    air_density: float = 1.225
    """rho: air density (kg/m^3), sea level ISA."""
    speed_mps: float = 10.0
    """v_UAV: constant cruise speed (m/s)."""
    max_speed_mps: float = 20.0
    """v_max: maximum speed (m/s)."""
    max_power_w: float = 200.0
    """P_max: power drawn at maximum speed, eq (5) (W)."""
    idle_power_w: float = 20.0
    """P_idle: power drawn by the airframe when idle, eq (5) (W)."""
    transmission_rate_bps: float = 1.0e6
    """r_trans: sensor-to-UAV data rate (bit/s)."""
    data_volume_bits: float = 2.0e7
    """c_data: data volume collected at each cluster's sink (bits), used where a scenario gives none."""
    battery_wh: float = 129.96
    """Energy of one full battery (Wh): a 6S 5700 mAh pack at 22.8 V (DJI TB48D, the Matrice 100's, whose
    take-off mass with it is 2.43 kg); see docs/model-notes.md."""
    reserve_percent: float = 20.0
    """Share of the battery kept in reserve and never planned for (%, in [0, 100))."""

    def __post_init__(self) -> None:
        for name in (
            "mass_kg",
            "gravity",
            "propeller_radius_m",
            "air_density",
            "speed_mps",
            "max_speed_mps",
            "max_power_w",
            "transmission_rate_bps",
        ):
            _finite_positive(name, getattr(self, name))
        for name in ("idle_power_w", "data_volume_bits"):
            _finite_nonnegative(name, getattr(self, name))
        _finite_positive("battery_wh", self.battery_wh)
        _check(
            isinstance(self.reserve_percent, (int, float)) and 0 <= self.reserve_percent < 100,
            "reserve_percent",
            self.reserve_percent,
            "a number in [0, 100)",
        )
        _positive_int("num_propellers", self.num_propellers)
        _check(
            self.speed_mps <= self.max_speed_mps,
            "speed_mps",
            self.speed_mps,
            f"<= max_speed_mps ({self.max_speed_mps})",
        )
        _check(
            self.idle_power_w <= self.max_power_w,
            "idle_power_w",
            self.idle_power_w,
            f"<= max_power_w ({self.max_power_w})",
        )

    @property
    def battery_j(self) -> float:
        """Energy of one full battery (J)."""
        return self.battery_wh * 3600.0

    @property
    def usable_energy_j(self) -> float:
        """Energy one sortie may plan for (J): the battery less its reserve."""
        return self.battery_j * (1.0 - self.reserve_percent / 100.0)


@dataclass(frozen=True)
class ScenarioParams:
    """How a synthetic WSN deployment is generated (the paper's setting by default, section 5.1)."""

    num_sensors: int = 200
    """Number of ground sensors."""
    num_clusters: int = 20
    """K: number of clusters (sub-WSNs); sensors are split as evenly as possible."""
    width_m: float = 7000.0
    """Area width along x (m); 7 km x 2 km = the paper's 7 x 20 (x10^5) m^2."""
    depth_m: float = 2000.0
    """Area depth along y (m)."""
    cluster_spread_m: float = 150.0
    """Standard deviation of sensor positions around their cluster centre (m)."""
    flight_height_m: float = 100.0
    """h: UAV flight height stored with the scenario (m)."""

    def __post_init__(self) -> None:
        _positive_int("num_clusters", self.num_clusters, 2)
        _positive_int("num_sensors", self.num_sensors, 2)
        _check(
            self.num_sensors >= self.num_clusters,
            "num_sensors",
            self.num_sensors,
            f">= num_clusters ({self.num_clusters})",
        )
        for name in ("width_m", "depth_m", "cluster_spread_m"):
            _finite_positive(name, getattr(self, name))
        _finite_nonnegative("flight_height_m", self.flight_height_m)


@dataclass(frozen=True)
class AgentParams:
    """One deep Q-learner (Table 1 of the paper)."""

    learning_rate: float = 1e-3
    """LR: Adam learning rate."""
    gamma: float = 0.9
    """gamma: discount factor."""
    batch_size: int = 256
    """BS: minibatch size of one learning step."""
    memory_capacity: int = 1000
    """MC: replay memory capacity (transitions)."""
    target_update_interval: int = 500
    """NI: learning steps between target-network copies."""
    epsilon_start: float = 0.9
    """epsilon: initial probability of acting greedily (from the network)."""
    epsilon_growth: float = 1.000027
    """epsilon_dis: factor by which the greedy probability grows per decision (see Model notes)."""
    hidden: int = 64
    """Width of the two hidden layers."""
    dueling: bool = False
    """True: Dueling architecture (value + advantage - mean advantage); False: plain DQN."""

    def __post_init__(self) -> None:
        _check(
            isinstance(self.learning_rate, (int, float)) and 0 < self.learning_rate <= 1,
            "learning_rate",
            self.learning_rate,
            "in (0, 1]",
        )
        _check(
            isinstance(self.gamma, (int, float)) and 0 <= self.gamma <= 1, "gamma", self.gamma, "in [0, 1]"
        )
        _positive_int("batch_size", self.batch_size)
        _positive_int("memory_capacity", self.memory_capacity)
        _positive_int("target_update_interval", self.target_update_interval)
        _positive_int("hidden", self.hidden)
        _check(
            isinstance(self.epsilon_start, (int, float)) and 0 <= self.epsilon_start <= 1,
            "epsilon_start",
            self.epsilon_start,
            "in [0, 1]",
        )
        _check(
            isinstance(self.epsilon_growth, (int, float)) and 1 <= self.epsilon_growth <= 2,
            "epsilon_growth",
            self.epsilon_growth,
            "in [1, 2]",
        )


def chp_defaults(dueling: bool = False) -> AgentParams:
    """Table 1, CHP column: LR 0.001, BS 256, MC 1000, NI 500, gamma 0.9, epsilon_dis 1.000027."""
    return AgentParams(
        learning_rate=1e-3,
        batch_size=256,
        memory_capacity=1000,
        epsilon_growth=1.000027,
        dueling=dueling,
        hidden=64,
    )


def nop_defaults(dueling: bool = False) -> AgentParams:
    """Table 1, NOP column: LR 0.004 (DQN) / 0.01 (Dueling), BS 512, MC 3000, NI 500, gamma 0.9, 1.00014."""
    return AgentParams(
        learning_rate=0.01 if dueling else 0.004,
        batch_size=512,
        memory_capacity=3000,
        epsilon_growth=1.00014,
        dueling=dueling,
        hidden=128,
    )


def attention_nop_defaults() -> AgentParams:
    """The attention NOP (``gf-attention``): LR = the Adam step of its per-instance fine-tuning (EAS, Hottung
    et al. 2022); ε and ε_dis as Table 1's NOP, read as its sampling-temperature schedule. The replay and
    target-network fields are unused (it learns on-policy)."""
    return AgentParams(learning_rate=3e-3, epsilon_growth=1.00014, dueling=False, hidden=128)


CHP_NETWORKS = ("paper", "map")
"""``GameParams.chp_network``'s values: the paper's CHP, or the one that sees the map (Model note 35)."""


@dataclass(frozen=True)
class GameParams:
    """The Stackelberg game between the CHP and the NOP (section 4.3)."""

    nop_epochs: int = 4000
    """Total NOP training epochs (episodes = full tours) over the whole game: Table 1's budget."""
    rounds: int = 5
    """Game rounds (CHP phase then NOP phase); the NOP budget is split evenly across them."""
    chp_max_epochs: int = 400
    """Cap on CHP epochs (one joint decision of all K choosers) in one round."""
    chp_patience: int = 60
    """The CHP has converged when its greedy utility changed by < tolerance over this many epochs."""
    tolerance: float = 1e-3
    """Relative utility change below which a partner counts as unchanged (Nash test, CHP convergence)."""
    nop_parallel_tours: int = 16
    """NOP tours flown in lockstep (one batched forward and one learning step per move for all of them)."""
    nop_reward: str = "negative_distance"
    """NOP reward: 'negative_distance' (-d / mean leg) or 'paper' (eq 12: P_flight / d)."""
    chp_all_actions: bool = True
    """CHP learns the value of every candidate head of a chooser from each sample (it can price them all
    from the NOP's order), not only of the head it tried. False: the plain one-action DQN update."""
    local_search: bool = True
    """Each partner's answer is finished by local search (Model note 15): the NOP's tours by 2-opt and Or-opt
    with the sinks fixed, the CHP's sinks by the exact best sinks for the order and a look-ahead that prices
    its best candidate sink sets by the NOP's polished reply. False: the paper's learners alone."""
    local_search_candidates: int = 128
    """Best distinct sink sets of a CHP phase priced in the look-ahead (0: only the exact best sinks)."""
    local_search_tours: int = 4
    """Shortest tours of each lockstep batch that the NOP's local search polishes (plus the greedy one)."""
    reply_lookahead: int = 0
    """Games without local search and with the attention NOP (Model note 29): at the end of each CHP phase
    the leader takes up to this many steps of a look-ahead that prices sink moves by the follower's learned
    reply: every chooser proposes its best alternative sinks by its Q-values, one cluster at a time, the
    attention policy orders each proposal greedily, and the best reply cheaper than the phase's answer
    replaces it. No 2-opt, Or-opt or exact sinks. 0: off (the paper's alternating best responses)."""
    restart_at_equilibrium: bool = True
    """At a Nash equilibrium with budget left, play on from a perturbed copy (a double-bridge kick of the
    order) of the best route instead of stopping (Model note 16). False: stop at the first equilibrium."""
    double_q: bool = False
    """Use the double-DQN target (online argmax, target value) instead of the plain max."""
    uavs: int = 1
    """M: UAVs flying the route's sorties in parallel (``core.model.sorties``)."""
    objective: str = "energy"
    """What the sorties minimise: 'energy' (total) or 'makespan' (the longest UAV's time; M > 1 only)."""
    radio_range_m: float | None = None
    """Sensor radio range (m): only a node that reaches every member of its cluster may be its sink.
    None: unlimited (the paper)."""
    sensor_weight: float = 0.0
    """Weight of the sensors' energy per round (first-order radio model) in the route's cost; 0: the
    paper's objective, the UAV's energy alone."""
    battery_sorties: bool = True
    """The game plays on the energy of the route's exact split into battery-feasible sorties (the one-flight
    E_total of eq 1 while the route fits one battery). False: the paper's objective, eq (1) for one flight
    whatever the battery (results still report the sorties and the battery used); ``paper_method()``."""

    chp_network: str = "paper"
    """The CHP's network: 'paper' (section 4.1: K choosers, each reading the global one-hot state) or 'map'
    (gf-attention only, Model note 35: one small network shared by all clusters that scores each candidate
    sink from local map features; its size does not grow with K)."""

    def __post_init__(self) -> None:
        _positive_int("nop_epochs", self.nop_epochs)
        _positive_int("rounds", self.rounds)
        _positive_int("chp_max_epochs", self.chp_max_epochs)
        _positive_int("chp_patience", self.chp_patience)
        _positive_int("nop_parallel_tours", self.nop_parallel_tours)
        _check(
            isinstance(self.tolerance, (int, float)) and 0 <= self.tolerance < 1,
            "tolerance",
            self.tolerance,
            "in [0, 1)",
        )
        _check(
            self.nop_reward in ("negative_distance", "paper"),
            "nop_reward",
            self.nop_reward,
            "'negative_distance' or 'paper'",
        )
        _positive_int("local_search_candidates", self.local_search_candidates, minimum=0)
        _positive_int("local_search_tours", self.local_search_tours, minimum=0)
        _positive_int("reply_lookahead", self.reply_lookahead, minimum=0)
        for name in (
            "local_search",
            "restart_at_equilibrium",
            "chp_all_actions",
            "double_q",
            "battery_sorties",
        ):
            _check(isinstance(getattr(self, name), bool), name, getattr(self, name), "True or False")
        _positive_int("uavs", self.uavs)
        _check(
            self.objective in ("energy", "makespan"), "objective", self.objective, "'energy' or 'makespan'"
        )
        if self.radio_range_m is not None:
            _finite_positive("radio_range_m", self.radio_range_m)
        _finite_nonnegative("sensor_weight", self.sensor_weight)
        _check(self.chp_network in CHP_NETWORKS, "chp_network", self.chp_network, "'paper' or 'map'")

    @classmethod
    def paper_method(cls, **changes: Any) -> GameParams:
        """The paper's method: its learners alone (no local search), stopping at the first Nash equilibrium,
        on its objective (eq 1's one-flight energy, not the battery sorties')."""
        return cls(
            **{"local_search": False, "restart_at_equilibrium": False, "battery_sorties": False, **changes}
        )
