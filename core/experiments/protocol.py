"""What an experiment is made of: job specifications, pure data with a stable key.

A job is a pure function of its ``JobSpec``: the scenario is generated from the instance seed, every random
choice of the game from the run seed, and torch runs on one thread. Two runs of the same spec give the same
result document up to the wall-clock fields, whichever runner ran them. (PyVRP's reference search is
time-bounded, so a reference job repeats exactly only once its search has converged within the limit; on
the paper's 20-cluster instances it does well inside the default 10 s.)

The key of a job names it readably and ends in a digest of everything that defines it, defaults included:
the scenario parameters, the game parameters (the NOP epoch budget among them), the UAV, the learning
rates, the agents' Table 1 settings as the code resolves them now, and a fingerprint of the source of the
modules that compute a result (``code_fingerprint``). Changing ``--epochs``, a default in
``core.model.params`` or the learners' code gives new keys, so a stale result is never reused.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from core.algorithms import algorithm
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import Scenario, generate_scenario, paper_scenario

JOB_FORMAT_VERSION = 1
"""Bumped when the meaning of a job or the layout of its result changes (invalidates every key)."""

JobKind = Literal["train", "reference"]

COMPUTING_MODULES = (
    "model/params.py",
    "model/energy.py",
    "model/scenario.py",
    "model/gtsplib.py",
    "agents/networks.py",
    "agents/replay.py",
    "agents/schedule.py",
    "agents/chp.py",
    "agents/nop.py",
    "game/game.py",
    "game/events.py",
    "routing/localsearch.py",
    "routing/reference.py",
    "algorithms.py",
    "results.py",
    "solve.py",
)
"""The ``core`` modules whose source decides a job's result (paths under ``core/``): editing one gives every
job a new key; editing anything else (the CLI, the runs, the tables, the dashboard) keeps the stored jobs."""


@functools.cache
def code_fingerprint() -> str:
    """Digest of the source of ``COMPUTING_MODULES``."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in COMPUTING_MODULES:
        digest.update(name.encode() + b"\0" + (root / name).read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class InstanceSpec:
    """The scenario a job runs on: ``generate_scenario(params, default_rng(seed))``.

    With the default ``ScenarioParams`` this is ``paper_scenario(seed)`` (the paper's 200 sensors in 20
    clusters over 7 km x 2 km).
    """

    seed: int
    """Seed of the deployment generator."""
    params: ScenarioParams = field(default_factory=ScenarioParams)
    """How the deployment is generated."""

    @property
    def is_paper(self) -> bool:
        return self.params == ScenarioParams()

    @property
    def label(self) -> str:
        """``paper-seed3`` or ``K50x10-seed3`` (clusters x sensors per cluster)."""
        if self.is_paper:
            return f"paper-seed{self.seed}"
        p = self.params
        return f"K{p.num_clusters}x{p.num_sensors // p.num_clusters}-seed{self.seed}"

    def build(self) -> Scenario:
        if self.is_paper:
            return paper_scenario(self.seed)
        return generate_scenario(self.params, np.random.default_rng(self.seed), name=self.label)

    def to_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, "params": dataclasses.asdict(self.params)}

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> InstanceSpec:
        return cls(seed=int(doc["seed"]), params=ScenarioParams(**doc["params"]))


@dataclass(frozen=True)
class JobSpec:
    """One independent unit of an experiment: a training run, or the references of one instance.

    ``kind == "train"``: ``solve(instance, algo, seed, game=game, lr_nop=..., lr_chp=...)`` with the history.
    ``kind == "reference"``: PyVRP's near-optimal GTSP tour and its best tour through the central nodes
    ("central sinks, optimal order") on the instance, each searched for ``reference_time_limit_s``.
    """

    kind: JobKind
    instance: InstanceSpec
    seed: int
    """Run seed (the game's random choices; PyVRP's seed for a reference job)."""
    algo: str = "reference"
    """One of ``core.algorithms.RL_ALGORITHMS`` for a training run."""
    learning_rate_nop: float | None = None
    learning_rate_chp: float | None = None
    game: GameParams | None = None
    """Game parameters of a training run, fully resolved (``nop_epochs`` is the epoch budget)."""
    uav: UavParams = field(default_factory=UavParams)
    reference_time_limit_s: float | None = None
    """PyVRP search budget of each of the two references (s)."""

    def __post_init__(self) -> None:
        if self.kind == "train":
            algorithm(self.algo, rl=True)  # raises for an unknown name
            if self.game is None or self.learning_rate_nop is None:
                raise ValueError("a training job needs game parameters and a NOP learning rate")
        elif self.kind == "reference":
            t = self.reference_time_limit_s
            if not (isinstance(t, (int, float)) and math.isfinite(t) and t > 0):
                raise ValueError(f"reference_time_limit_s must be a finite number > 0, got {t!r}")
        else:
            raise ValueError(f"kind must be 'train' or 'reference', got {self.kind!r}")

    @property
    def epochs(self) -> int:
        return self.game.nop_epochs if self.game is not None else 0

    @property
    def label(self) -> str:
        """A short human label for progress lines."""
        if self.kind == "reference":
            return f"reference {self.instance.label}"
        label = algorithm(self.algo).label
        return f"{label} lr {self.learning_rate_nop:g} {self.instance.label} seed {self.seed}"

    def to_dict(self) -> dict[str, Any]:
        """The spec as JSON data (stored with every result)."""
        return {
            "kind": self.kind,
            "instance": self.instance.to_dict(),
            "seed": self.seed,
            "algo": self.algo,
            "learning_rate_nop": self.learning_rate_nop,
            "learning_rate_chp": self.learning_rate_chp,
            "game": None if self.game is None else dataclasses.asdict(self.game),
            "uav": dataclasses.asdict(self.uav),
            "reference_time_limit_s": self.reference_time_limit_s,
        }

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> JobSpec:
        return cls(
            kind=doc["kind"],
            instance=InstanceSpec.from_dict(doc["instance"]),
            seed=int(doc["seed"]),
            algo=doc["algo"],
            learning_rate_nop=doc["learning_rate_nop"],
            learning_rate_chp=doc["learning_rate_chp"],
            game=None if doc["game"] is None else GameParams(**doc["game"]),
            uav=UavParams(**doc["uav"]),
            reference_time_limit_s=doc["reference_time_limit_s"],
        )

    def _key_material(self) -> dict[str, Any]:
        material = {"format": JOB_FORMAT_VERSION, "code": code_fingerprint(), **self.to_dict()}
        if self.kind == "train":
            spec = algorithm(self.algo)
            material["agents"] = {
                "chp": dataclasses.asdict(spec.game_chp()),
                "nop": dataclasses.asdict(spec.nop_defaults()),
            }
        return material

    @property
    def key(self) -> str:
        """Stable file-name-safe id: readable prefix + digest of everything that defines the job."""
        text = json.dumps(self._key_material(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
        if self.kind == "reference":
            head = f"reference_{self.instance.label}_t{self.reference_time_limit_s:g}"
        else:
            head = (
                f"{self.algo}_lr{self.learning_rate_nop:g}_{self.instance.label}_s{self.seed}_ep{self.epochs}"
            )
        return f"{head}_{digest}"

    @property
    def cost_rank(self) -> int:
        """Rough relative cost, for starting the longest jobs first (G-F runs train the CHP too)."""
        if self.kind == "reference":
            return 1
        return 2 if algorithm(self.algo).plays_chp else 0


# ---------------------------------------------------------------------------------------------- tables 2-3


@dataclass(frozen=True)
class TableProtocol:
    """One of the paper's comparison tables: a G-F method against its baseline, over NOP learning rates."""

    name: str
    title: str
    method: str
    """The game-framework algorithm ("gf-dqn" / "gf-dueling")."""
    baseline: str
    """The central-sink baseline ("dqn" / "dueling")."""
    learning_rates: tuple[float, ...]
    """LR_NOP values (Table 1); LR_CHP stays at its default 0.001."""


TABLES = {
    "table2": TableProtocol(
        "table2",
        "Table 2: energy conservation of G-F DQN against DQN",
        "gf-dqn",
        "dqn",
        (0.004, 0.0004, 0.00004),
    ),
    "table3": TableProtocol(
        "table3",
        "Table 3: energy consumption of G-F Dueling against Dueling",
        "gf-dueling",
        "dueling",
        (0.01, 0.002, 0.0004),
    ),
}


def seed_list(seeds: int | Sequence[int]) -> list[int]:
    """``N`` -> ``[0, ..., N-1]``; a sequence is taken as it is."""
    if isinstance(seeds, int):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1, got {seeds}")
        return list(range(seeds))
    return [int(s) for s in seeds]


def _game(game: GameParams | None, epochs: int | None) -> GameParams:
    """The experiments measure the paper's learners, so they default to its method (no local search)."""
    game = game or GameParams.paper_method()
    return game if epochs is None else dataclasses.replace(game, nop_epochs=int(epochs))


def train_job(
    instance: InstanceSpec,
    algo: str,
    seed: int,
    learning_rate_nop: float | None,
    game: GameParams,
    uav: UavParams,
) -> JobSpec:
    """A training job with every default resolved (learning rates from Table 1 unless given)."""
    spec = algorithm(algo, rl=True)
    lr_nop = spec.nop_defaults().learning_rate if learning_rate_nop is None else float(learning_rate_nop)
    lr_chp = spec.chp_defaults().learning_rate if spec.plays_chp else None
    return JobSpec("train", instance, seed, algo, lr_nop, lr_chp, game, uav)


def reference_job(instance: InstanceSpec, time_limit_s: float, uav: UavParams) -> JobSpec:
    return JobSpec("reference", instance, instance.seed, uav=uav, reference_time_limit_s=float(time_limit_s))


def table_jobs(
    protocol: TableProtocol,
    seeds: int | Sequence[int],
    *,
    epochs: int | None = None,
    scenario: ScenarioParams | None = None,
    game: GameParams | None = None,
    uav: UavParams | None = None,
    ref_time_limit_s: float = 10.0,
) -> list[JobSpec]:
    """Every job of a table: method and baseline at each learning rate on each seed, plus one reference job
    per seed. Seed s runs on the instance generated from s (``paper_scenario(s)`` by default)."""
    scenario = scenario or ScenarioParams()
    game = _game(game, epochs)
    uav = uav or UavParams()
    jobs: list[JobSpec] = []
    for seed in seed_list(seeds):
        instance = InstanceSpec(seed, scenario)
        for lr in protocol.learning_rates:
            for algo in (protocol.baseline, protocol.method):
                jobs.append(train_job(instance, algo, seed, lr, game, uav))
        jobs.append(reference_job(instance, ref_time_limit_s, uav))
    return jobs


# ---------------------------------------------------------------------------------------------- scaling

SCALING_CLUSTERS = (10, 20, 50, 100)
SCALING_ALGORITHMS = ("gf-dueling", "dueling")
SENSORS_PER_CLUSTER = 10


def scaled_scenario_params(num_clusters: int, base: ScenarioParams | None = None) -> ScenarioParams:
    """The paper's deployment with ``num_clusters`` clusters of 10 sensors and the same sensor density.

    The area grows in proportion to K with the paper's 7:2 aspect ratio (both sides times sqrt(K / 20));
    K = 20 gives exactly the paper's setting.
    """
    base = base or ScenarioParams()
    factor = math.sqrt(num_clusters / base.num_clusters)
    return dataclasses.replace(
        base,
        num_clusters=num_clusters,
        num_sensors=SENSORS_PER_CLUSTER * num_clusters,
        width_m=base.width_m * factor,
        depth_m=base.depth_m * factor,
    )


def scaling_jobs(
    clusters: Sequence[int],
    seeds: int | Sequence[int],
    *,
    epochs: int | None = None,
    algos: Sequence[str] = SCALING_ALGORITHMS,
    game: GameParams | None = None,
    uav: UavParams | None = None,
    ref_time_limit_s: float = 10.0,
) -> list[JobSpec]:
    """Each algorithm (Table 1 learning rates) on each K and seed, plus one reference job per (K, seed)."""
    game = _game(game, epochs)
    uav = uav or UavParams()
    jobs: list[JobSpec] = []
    for k in clusters:
        params = scaled_scenario_params(int(k))
        for seed in seed_list(seeds):
            instance = InstanceSpec(seed, params)
            for algo in algos:
                jobs.append(train_job(instance, algo, seed, None, game, uav))
            jobs.append(reference_job(instance, ref_time_limit_s, uav))
    return jobs
