"""Pretraining the attention NOP across generated WSN instances (POMO REINFORCE, shared multi-start baseline).

Instances come from the project's own generator (``core.model.scenario.generate_scenario``) with mixed K,
area sizes and aspect ratios, cluster spreads and base-station positions (some with no base station, the
GTSPLIB cycle); the sink of each cluster is drawn anywhere in the cluster, so the policy fits whatever sinks
the CHP proposes. Each step draws one K (log-uniform in the range, so small and large K cost alike), a batch
of instances of that K, and P first moves per instance; the loss is REINFORCE with the mean length of an
instance's P rollouts as the baseline.

A fixed validation set (its own seed) is solved once by the reference (PyVRP through the same sinks,
``core.routing.reference.solve_reference`` with ``heads_allowed``) and cached next to the weights; every few
minutes the policy's greedy multi-start x 8-symmetry tours are measured against it (mean gap, %).

Files, for ``--out FILE``: FILE (the weights with the best validation gap so far, a ``load_policy`` file),
FILE.ckpt (everything to resume exactly: model, optimiser, RNG states, step, minutes, learning curve) and
FILE.valid.npz (the validation instances and their reference lengths).
"""

from __future__ import annotations

import dataclasses
import io
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from core.agents.attention import (
    AttentionPolicy,
    PolicyConfig,
    WeightsError,
    load_policy,
    policy_tour,
    random_symmetry,
    save_policy,
    tour_lengths,
)
from core.model.params import ScenarioParams
from core.model.scenario import Scenario, generate_scenario

CKPT_FORMAT = "uav-wsn-attention-pretrain"
CKPT_VERSION = 1
VALIDATION_SEED = 20261215
VALIDATION_KS = (10, 20, 30, 50, 100)
VALIDATION_PER_K = 8


@dataclass(frozen=True)
class PretrainConfig:
    """How the policy is pretrained."""

    min_clusters: int = 10
    max_clusters: int = 100
    learning_rate: float = 2e-4
    rollouts_cost: int = 25_600
    """Batch size B and starts P are set so that B * P * K (decoding cost) stays about this."""
    max_starts: int = 32
    """POMO first moves per instance (all of them when K is smaller)."""
    max_batch: int = 128
    grad_clip: float = 1.0
    validate_every_min: float = 3.0
    checkpoint_every_min: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (2 <= self.min_clusters <= self.max_clusters):
            raise ValueError(
                f"clusters must be a range 2 <= MIN <= MAX, got {self.min_clusters}-{self.max_clusters}"
            )
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ValueError(f"learning_rate must be a finite number > 0, got {self.learning_rate!r}")

    def batch_shape(self, k: int) -> tuple[int, int]:
        """(B instances, P starts) of a step at K clusters."""
        p = min(k, self.max_starts)
        b = int(np.clip(round(self.rollouts_cost / (p * k)), 4, self.max_batch))
        return b, p


# --------------------------------------------------------------------------------------------- instances


def sample_scenario(
    rng: np.random.Generator, k: int, cycle: bool | None = None
) -> tuple[Scenario, np.ndarray]:
    """A generated WSN deployment with K clusters and a random sink in every cluster: (scenario, heads).

    Width 1-10 km, depth/width log-uniform in [0.2, 1], cluster spread 5-40 % of the mean spacing
    sqrt(area / K), 3-10 sensors per cluster. Base station: 60 % at the middle of the left edge (the
    generator's own), 25 % anywhere in the area, 15 % none (a cycle, as GTSPLIB's); ``cycle`` forces the
    last (True) or one of the first two (False).
    """
    width = rng.uniform(1000.0, 10000.0)
    depth = width * math.exp(rng.uniform(math.log(0.2), 0.0))
    spread = rng.uniform(0.05, 0.4) * math.sqrt(width * depth / k)
    per = int(rng.integers(3, 11))
    params = ScenarioParams(
        num_sensors=k * per, num_clusters=k, width_m=width, depth_m=depth, cluster_spread_m=spread
    )
    sc = generate_scenario(params, rng)
    u = rng.random()
    if cycle is not None:
        u = 0.9 if cycle else u * 0.85
    if u >= 0.6:
        base = None if u >= 0.85 else np.array([rng.uniform(0, width), rng.uniform(0, depth)], dtype=float)
        sc = dataclasses.replace(sc, base_station=base)
    heads = np.array([rng.choice(m) for m in sc.members], dtype=np.int64)
    return sc, heads


def sample_points(rng: np.random.Generator, k: int, cycle: bool | None = None) -> np.ndarray:
    """(N, 2) normalised tour points of one ``sample_scenario`` instance (N = K + 1 with a base, else K)."""
    from core.agents.attention import normalise, points_for

    sc, heads = sample_scenario(rng, k, cycle)
    return normalise(points_for(sc, heads))[0]


def sample_k(rng: np.random.Generator, lo: int, hi: int) -> int:
    """K log-uniform in [lo, hi]."""
    return int(min(hi, math.floor(math.exp(rng.uniform(math.log(lo), math.log(hi + 1))))))


# --------------------------------------------------------------------------------------------- validation


@dataclass
class ValidationSet:
    """Fixed instances (tour points) and their reference tour lengths."""

    points: list[np.ndarray]
    reference: np.ndarray
    ks: np.ndarray

    def save(self, path: Path) -> None:
        from core.atomic import write_bytes_atomic

        buf = io.BytesIO()
        np.savez(
            buf,
            reference=self.reference,
            ks=self.ks,
            **{f"points{i}": p for i, p in enumerate(self.points)},
        )
        write_bytes_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: Path) -> ValidationSet:
        with np.load(path) as z:
            ref = z["reference"]
            return cls(points=[z[f"points{i}"] for i in range(len(ref))], reference=ref, ks=z["ks"])


def validation_instances(
    seed: int = VALIDATION_SEED, ks: tuple[int, ...] = VALIDATION_KS, per_k: int = VALIDATION_PER_K
) -> list[tuple[Scenario, np.ndarray]]:
    """The fixed validation instances: ``per_k`` of each K, drawn like the training ones, own seed."""
    rng = np.random.default_rng(seed)
    return [sample_scenario(rng, k) for k in ks for _ in range(per_k)]


def build_validation(
    ks: tuple[int, ...] = VALIDATION_KS, per_k: int = VALIDATION_PER_K, seed: int = VALIDATION_SEED
) -> ValidationSet:
    """Solve the validation instances with the reference (PyVRP through the fixed sinks, 0.03 s a cluster)."""
    from core.agents.attention import points_for
    from core.routing.reference import solve_reference

    pts, ref, kk = [], [], []
    for sc, heads in validation_instances(seed, ks, per_k):
        r = solve_reference(sc, heads_allowed=heads, time_limit_s=max(0.3, 0.03 * sc.num_clusters), seed=0)
        pts.append(points_for(sc, heads))
        ref.append(r.tour_length)
        kk.append(sc.num_clusters)
    return ValidationSet(points=pts, reference=np.array(ref), ks=np.array(kk))


def validation_gaps(policy: AttentionPolicy, valid: ValidationSet) -> np.ndarray:
    """Gap (%) of the policy's greedy multi-start x 8-symmetry tour to the reference, per instance."""
    policy.eval()
    out = np.array([policy_tour(policy, p)[1] / r - 1.0 for p, r in zip(valid.points, valid.reference)])
    return 100.0 * out


# --------------------------------------------------------------------------------------------- training


@dataclass
class TrainState:
    step: int = 0
    minutes: float = 0.0
    best_gap: float = float("inf")
    curve: list[dict] = field(default_factory=list)  # {"minutes", "step", "gap", "gap_by_k"}


def _ckpt_document(policy, opt, rng, gen, state: TrainState, config: PretrainConfig, meta: dict) -> dict:
    return {
        "format": CKPT_FORMAT,
        "version": CKPT_VERSION,
        "config": asdict(config),
        "policy_config": asdict(policy.config),
        "model": policy.state_dict(),
        "optimizer": opt.state_dict(),
        "numpy_rng": rng.bit_generator.state,
        "torch_rng": gen.get_state(),
        "state": asdict(state),
        "meta": meta,
    }


def save_checkpoint(path: Path, doc: dict) -> None:
    from core.atomic import write_bytes_atomic

    buf = io.BytesIO()
    torch.save(doc, buf)
    write_bytes_atomic(path, buf.getvalue())


def load_checkpoint(path: Path) -> dict:
    try:
        doc = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise WeightsError(f"{path}: no checkpoint to resume from") from None
    except Exception as e:  # noqa: BLE001 - a damaged file raises many kinds
        first = str(e).strip().splitlines()[0][:120] if str(e).strip() else type(e).__name__
        raise WeightsError(f"{path}: not a readable pretraining checkpoint ({first})") from None
    if not isinstance(doc, dict) or doc.get("format") != CKPT_FORMAT or doc.get("version") != CKPT_VERSION:
        raise WeightsError(f"{path}: not a pretraining checkpoint of this version")
    return doc


def train_step(
    policy: AttentionPolicy,
    opt: torch.optim.Optimizer,
    rng: np.random.Generator,
    gen: torch.Generator,
    config: PretrainConfig,
) -> dict:
    """One REINFORCE step on a fresh batch; returns {"k", "batch", "starts", "loss", "length"}."""
    policy.train()
    k = sample_k(rng, config.min_clusters, config.max_clusters)
    b, p = config.batch_shape(k)
    # Cycles have N = K points, tours from a base N = K + 1: a step holds one N, so its batch is all
    # cycles (15 % of the steps) or all base-station tours.
    cycle = bool(rng.random() < 0.15)
    pts = [sample_points(rng, k, cycle) for _ in range(b)]
    xy = random_symmetry(torch.as_tensor(np.stack(pts), dtype=torch.float32), generator=gen)
    bb, n = xy.shape[0], xy.shape[1]
    if p >= n - 1:
        first = torch.arange(1, n).expand(bb, -1).contiguous()
    else:
        first = torch.stack([torch.randperm(n - 1, generator=gen)[:p] + 1 for _ in range(bb)])
    enc = policy.encode(xy)
    tours, logp = policy.rollout(enc, first, generator=gen)
    lengths = tour_lengths(xy, tours)
    advantage = lengths - lengths.mean(dim=1, keepdim=True)
    loss = (advantage.detach() * logp).mean()
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
    opt.step()
    return {
        "k": k,
        "batch": bb,
        "starts": first.shape[1],
        "loss": float(loss.detach()),
        "length": float(lengths.mean()),
    }


def pretrain(
    out: str | Path,
    minutes: float,
    config: PretrainConfig | None = None,
    resume: bool = False,
    progress: Callable[[TrainState, dict], None] | None = None,
    command: str = "",
    valid_ks: tuple[int, ...] = VALIDATION_KS,
    valid_per_k: int = VALIDATION_PER_K,
    log: Callable[[str], None] | None = None,
    max_steps: int | None = None,
    learning_rate: float | None = None,
    init: str | Path | None = None,
) -> TrainState:
    """Train until ``minutes`` of training in all (resumed runs count what they had), validating and
    checkpointing on the way; writes FILE, FILE.ckpt and FILE.valid.npz (see the module docstring).

    ``max_steps`` also stops at that step count (in all), with a checkpoint (tests use it: minutes are
    wall-clock and differ between machines). ``learning_rate`` on a resumed run replaces the checkpoint's
    (a step decay of the schedule: the change is kept in the checkpoint's config and commands).

    ``init`` starts a new run (no checkpoint yet) from a weights file (``load_policy``): its model and
    its minutes, step and commands carry on, the optimiser starts afresh (a weights file holds no Adam
    moments) and the instances come from ``config.seed`` (choose a seed the earlier run did not use)."""
    out = Path(out)
    ckpt_path = Path(f"{out}.ckpt")
    valid_path = Path(f"{out}.valid.npz")
    if resume:
        doc = load_checkpoint(ckpt_path)
        config = PretrainConfig(**doc["config"])
        policy = AttentionPolicy(PolicyConfig(**doc["policy_config"]))
        policy.load_state_dict(doc["model"])
        opt = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
        opt.load_state_dict(doc["optimizer"])
        if learning_rate is not None:
            config = replace(config, learning_rate=learning_rate)
            for group in opt.param_groups:
                group["lr"] = learning_rate
        rng = np.random.default_rng()
        rng.bit_generator.state = doc["numpy_rng"]
        gen = torch.Generator()
        gen.set_state(doc["torch_rng"])
        state = TrainState(**doc["state"])
        meta = dict(doc.get("meta") or {})
        meta.setdefault("commands", []).append(command)
    else:
        config = config or PretrainConfig()
        torch.manual_seed(config.seed)
        state = TrainState()
        meta = {"commands": [command]}
        if init is not None:
            policy, init_meta = load_policy(init)
            state.minutes = float(init_meta.get("minutes", 0.0))
            state.step = int(init_meta.get("step", 0))
            meta["commands"] = [*init_meta.get("commands", []), command]
            meta["init"] = str(init)
        else:
            policy = AttentionPolicy()
        opt = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
        rng = np.random.default_rng(config.seed)
        gen = torch.Generator()
        gen.manual_seed(config.seed)
    if valid_path.exists():
        valid = ValidationSet.load(valid_path)
    else:
        if log:
            log(f"solving the validation set with the reference -> {valid_path}")
        valid = build_validation(valid_ks, valid_per_k)
        valid.save(valid_path)

    def checkpoint() -> None:
        save_checkpoint(ckpt_path, _ckpt_document(policy, opt, rng, gen, state, config, meta))

    def validate() -> None:
        gaps = validation_gaps(policy, valid)
        by_k = {int(k): float(gaps[valid.ks == k].mean()) for k in np.unique(valid.ks)}
        point = {
            "minutes": round(state.minutes, 3),
            "step": state.step,
            "gap": float(gaps.mean()),
            "gap_by_k": by_k,
        }
        state.curve.append(point)
        if point["gap"] < state.best_gap:
            state.best_gap = point["gap"]
            save_policy(
                policy,
                out,
                {
                    "minutes": state.minutes,
                    "step": state.step,
                    "validation_gap_pct": point["gap"],
                    "validation_gap_by_k": by_k,
                    "validation": f"{len(valid.reference)} instances, K {sorted(by_k)}, seed {VALIDATION_SEED}",  # noqa: E501
                    "config": asdict(config),
                    "commands": meta["commands"],
                },
            )
        if log:
            log(f"minutes {state.minutes:.2f} step {state.step} validation gap {point['gap']:.3f} % {by_k}")

    if not state.curve:
        validate()
        checkpoint()
    last_valid = last_ckpt = state.minutes
    info: dict = {}
    while state.minutes < minutes and (max_steps is None or state.step < max_steps):
        t0 = time.perf_counter()
        info = train_step(policy, opt, rng, gen, config)
        state.step += 1
        state.minutes += (time.perf_counter() - t0) / 60.0
        if progress:
            progress(state, info)
        if state.minutes - last_valid >= config.validate_every_min or state.minutes >= minutes:
            validate()
            last_valid = state.minutes
        done = state.minutes >= minutes or (max_steps is not None and state.step >= max_steps)
        if state.minutes - last_ckpt >= config.checkpoint_every_min or done:
            checkpoint()
            last_ckpt = state.minutes
    return state
