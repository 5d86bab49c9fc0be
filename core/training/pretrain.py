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

Several processes (``torchrun ... -m core pretrain``, ``core.training.distributed``, Model note 31): each
step's global batch of B instances is one batch, whatever the number of ranks. Every rank draws the same K,
the same B instance seeds, symmetries and POMO first moves and the same sampling noise for the whole global
batch from the shared generators (the numpy ``rng`` and the torch ``gen``, seeded alike on every rank), then
keeps its slice of B / world rows: it builds only its own instances, each from its own seed, and decodes them
with the rollout's inverse-CDF sampling at the rows' own uniforms (``AttentionPolicy.rollout``'s ``noise``),
so a slice samples exactly as it would in the whole batch. What every rank draws for the whole batch is cheap
next to its share of the rollout (B seeds, B symmetries, B permutations of the starts and B x P x (N - 2)
uniforms; the instances, 2-6 ms each here, are built by their own rank only). The policy is wrapped in
DistributedDataParallel, which averages the ranks' gradients (the mean over equal shards is the mean over the
batch), and Adam takes one step per global batch, on every rank alike. Rank 0 alone reads the checkpoint or
``init`` weights (handing them to the others), writes FILE, FILE.ckpt and FILE.valid.npz, validates (the
others wait at a barrier) and reports; its clock is every rank's, so all of them validate, checkpoint and stop
at the same steps. B is rounded up to a multiple of ``PretrainConfig.batch_multiple``, which a run on W ranks
raises to a multiple of W and the checkpoint keeps: a checkpoint written on 2 ranks resumes in 1 process on
the same global batches, and vice versa (a 1-process run resumed on 2 ranks rounds B up from then on where it
is odd). The checkpoint is the same file in both modes (DDP keeps one model, so one optimiser state). One
process draws the same way, so 1 and N processes follow one random stream and compute the same updates (to
float rounding: the gradient is summed in another order).

Random stream: checkpoints written before the global-batch draws (instance seeds and the rollout's noise
instead of one instance after another and ``torch.multinomial``) have the same format and resume, but on
another random stream than the code that wrote them would have followed.
"""

from __future__ import annotations

import copy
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
    policy_document,
    policy_from_document,
    policy_tour,
    save_policy,
    symmetries,
    tour_lengths,
)
from core.model.params import ScenarioParams
from core.model.scenario import Scenario, generate_scenario
from core.training.distributed import Distributed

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
    batch_multiple: int = 1
    """B is rounded up to a multiple of this (a run on W ranks makes it a multiple of W: each rank decodes
    B / W instances)."""
    min_aspect: float = 0.2
    """Instances' depth / width is log-uniform in [min_aspect, 1] (0.01 reaches the long strips of a line
    of clusters along a road or a pipeline)."""
    curriculum_from: int = 0
    """With ``curriculum_steps``: the largest K of a step rises linearly from this to ``max_clusters``
    over the first ``curriculum_steps`` steps (0: no curriculum)."""
    curriculum_steps: int = 0
    curriculum_origin: int = 0
    """The step the curriculum starts at: a run from ``init`` carries on that run's step count."""
    validation_starts: int = 0
    """First moves per symmetry of the validation's greedy tours (0: all; large K needs fewer)."""

    def __post_init__(self) -> None:
        if not (2 <= self.min_clusters <= self.max_clusters):
            raise ValueError(
                f"clusters must be a range 2 <= MIN <= MAX, got {self.min_clusters}-{self.max_clusters}"
            )
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ValueError(f"learning_rate must be a finite number > 0, got {self.learning_rate!r}")
        for name in ("rollouts_cost", "max_starts", "max_batch", "batch_multiple"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not (0 < self.min_aspect <= 1):
            raise ValueError(f"min_aspect must be in (0, 1], got {self.min_aspect!r}")
        for name in ("curriculum_from", "curriculum_steps", "curriculum_origin", "validation_starts"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")

    def k_range(self, step: int) -> tuple[int, int]:
        """The (smallest, largest) K of a step: the curriculum's range at that step."""
        done = step - self.curriculum_origin
        if not self.curriculum_steps or done >= self.curriculum_steps:
            return self.min_clusters, self.max_clusters
        lo = max(self.min_clusters, min(self.curriculum_from, self.max_clusters))
        hi = lo + (self.max_clusters - lo) * max(done, 0) / self.curriculum_steps
        return self.min_clusters, int(round(hi))

    def batch_shape(self, k: int) -> tuple[int, int]:
        """(B instances of the global batch, P starts) of a step at K clusters."""
        p = min(k, self.max_starts)
        b = int(np.clip(round(self.rollouts_cost / (p * k)), 4, self.max_batch))
        return -(-b // self.batch_multiple) * self.batch_multiple, p

    def for_ranks(self, world_size: int) -> PretrainConfig:
        """This config with ``batch_multiple`` a multiple of ``world_size`` (itself when it is one)."""
        m = self.batch_multiple * world_size // math.gcd(self.batch_multiple, world_size)
        return self if m == self.batch_multiple else replace(self, batch_multiple=m)


# --------------------------------------------------------------------------------------------- instances


def sample_scenario(
    rng: np.random.Generator, k: int, cycle: bool | None = None, min_aspect: float = 0.2
) -> tuple[Scenario, np.ndarray]:
    """A generated WSN deployment with K clusters and a random sink in every cluster: (scenario, heads).

    Width 1-10 km, depth/width log-uniform in [0.2, 1], cluster spread 5-40 % of the mean spacing
    sqrt(area / K), 3-10 sensors per cluster. Base station: 60 % at the middle of the left edge (the
    generator's own), 25 % anywhere in the area, 15 % none (a cycle, as GTSPLIB's); ``cycle`` forces the
    last (True) or one of the first two (False).
    """
    width = rng.uniform(1000.0, 10000.0)
    depth = width * math.exp(rng.uniform(math.log(min_aspect), 0.0))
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


def sample_points(
    rng: np.random.Generator, k: int, cycle: bool | None = None, min_aspect: float = 0.2
) -> np.ndarray:
    """(N, 2) normalised tour points of one ``sample_scenario`` instance (N = K + 1 with a base, else K)."""
    from core.agents.attention import normalise, points_for

    sc, heads = sample_scenario(rng, k, cycle, min_aspect)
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
    seed: int = VALIDATION_SEED,
    ks: tuple[int, ...] = VALIDATION_KS,
    per_k: int = VALIDATION_PER_K,
    min_aspect: float = 0.2,
) -> list[tuple[Scenario, np.ndarray]]:
    """The fixed validation instances: ``per_k`` of each K, drawn like the training ones, own seed."""
    rng = np.random.default_rng(seed)
    return [sample_scenario(rng, k, min_aspect=min_aspect) for k in ks for _ in range(per_k)]


def build_validation(
    ks: tuple[int, ...] = VALIDATION_KS,
    per_k: int = VALIDATION_PER_K,
    seed: int = VALIDATION_SEED,
    min_aspect: float = 0.2,
) -> ValidationSet:
    """Solve the validation instances with the reference (PyVRP through the fixed sinks, 0.03 s a cluster)."""
    from core.agents.attention import points_for
    from core.routing.reference import solve_reference

    pts, ref, kk = [], [], []
    for sc, heads in validation_instances(seed, ks, per_k, min_aspect):
        r = solve_reference(sc, heads_allowed=heads, time_limit_s=max(0.3, 0.03 * sc.num_clusters), seed=0)
        pts.append(points_for(sc, heads))
        ref.append(r.tour_length)
        kk.append(sc.num_clusters)
    return ValidationSet(points=pts, reference=np.array(ref), ks=np.array(kk))


def validation_gaps(policy: AttentionPolicy, valid: ValidationSet, max_starts: int = 0) -> np.ndarray:
    """Gap (%) of the policy's greedy multi-start x 8-symmetry tour to the reference, per instance
    (``max_starts`` first moves, 0: all)."""
    policy.eval()
    starts = max_starts or None
    pairs = zip(valid.points, valid.reference)
    out = np.array([policy_tour(policy, p, max_starts=starts)[1] / r - 1.0 for p, r in pairs])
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


@dataclass
class Batch:
    """One rank's rows of a step's global batch (all of it for the single process)."""

    k: int
    size: int
    """B, the global batch's instances (a multiple of the ranks)."""
    xy: torch.Tensor  # (B / world, N, 2) normalised points, each under its symmetry
    first: torch.Tensor  # (B / world, P) POMO first moves in 1..N-1
    noise: torch.Tensor  # (B / world, P, N - 2) the sampling's uniforms (``AttentionPolicy.rollout``)


def draw_batch(
    rng: np.random.Generator,
    gen: torch.Generator,
    config: PretrainConfig,
    rank: int = 0,
    world_size: int = 1,
    step: int = 0,
) -> Batch:
    """A step's global batch drawn from the shared generators, and this rank's rows of it.

    Every rank draws the same (K, cycle or not, B instance seeds, B symmetries, B sets of first moves,
    the noise of all B x P rollouts) and keeps rows ``rank * B / world`` to ``(rank + 1) * B / world``;
    it builds only those instances, each from its own seed, so a rank's rows are those of the whole batch.
    """
    k = sample_k(rng, *config.k_range(step))
    b, p = config.batch_shape(k)
    if b % world_size:
        raise ValueError(f"the global batch ({b}) must be a multiple of the {world_size} ranks")
    # Cycles have N = K points, tours from a base N = K + 1: a step holds one N, so its batch is all
    # cycles (15 % of the steps) or all base-station tours.
    cycle = bool(rng.random() < 0.15)
    seeds = rng.integers(0, 2**63 - 1, size=b)
    n = k if cycle else k + 1
    pick = torch.randint(0, 8, (b,), generator=gen)
    if p >= n - 1:
        first = torch.arange(1, n).expand(b, -1).contiguous()
    else:
        first = torch.stack([torch.randperm(n - 1, generator=gen)[:p] + 1 for _ in range(b)])
    noise = torch.rand(b, first.shape[1], max(n - 2, 0), generator=gen)
    rows = slice(rank * b // world_size, (rank + 1) * b // world_size)
    pts = [
        sample_points(np.random.default_rng(int(seed)), k, cycle, config.min_aspect) for seed in seeds[rows]
    ]
    xy = torch.as_tensor(np.stack(pts), dtype=torch.float32)
    mine = xy.shape[0]
    xy = symmetries(xy).view(8, mine, n, 2)[pick[rows], torch.arange(mine)]
    return Batch(k=k, size=b, xy=xy, first=first[rows], noise=noise[rows])


class PomoLoss(torch.nn.Module):
    """The REINFORCE loss of a batch with the mean of an instance's P rollouts as its baseline: the module
    DistributedDataParallel wraps (its backward averages the ranks' gradients)."""

    def __init__(self, policy: AttentionPolicy) -> None:
        super().__init__()
        self.policy = policy

    def forward(
        self, xy: torch.Tensor, first: torch.Tensor, noise: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        enc = self.policy.encode(xy)
        tours, logp = self.policy.rollout(enc, first, noise=noise)
        lengths = tour_lengths(xy, tours)
        advantage = lengths - lengths.mean(dim=1, keepdim=True)
        return (advantage.detach() * logp).mean(), lengths


class Trainer:
    """The policy, its optimiser and the shared generators of one rank: ``step`` takes one REINFORCE step
    on a fresh global batch (this rank's rows of it)."""

    def __init__(
        self,
        policy: AttentionPolicy,
        opt: torch.optim.Optimizer,
        rng: np.random.Generator,
        gen: torch.Generator,
        config: PretrainConfig,
        dist: Distributed | None = None,
    ) -> None:
        self.policy, self.opt, self.rng, self.gen, self.config = policy, opt, rng, gen, config
        self.dist = dist or Distributed()
        self.loss = self.dist.wrap(PomoLoss(policy))

    def step(self, step: int = 0) -> dict:
        """One step (the ``step``-th: the curriculum's K range); returns {"k", "batch", "starts", "loss",
        "length"} of this rank's rows."""
        d = self.dist
        batch = draw_batch(self.rng, self.gen, self.config, d.rank, d.world_size, step)
        self.policy.train()
        loss, lengths = self.loss(batch.xy.to(d.device), batch.first.to(d.device), batch.noise.to(d.device))
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.config.grad_clip)
        self.opt.step()
        return {
            "k": batch.k,
            "batch": batch.size,
            "starts": batch.first.shape[1],
            "loss": float(loss.detach()),
            "length": float(lengths.detach().mean()),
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
    dist: Distributed | None = None,
    distance_bias: bool = False,
) -> TrainState:
    """Train until ``minutes`` of training in all (resumed runs count what they had), validating and
    checkpointing on the way; writes FILE, FILE.ckpt and FILE.valid.npz (see the module docstring).

    ``max_steps`` also stops at that step count (in all), with a checkpoint (tests use it: minutes are
    wall-clock and differ between machines). ``learning_rate`` on a resumed run replaces the checkpoint's
    (a step decay of the schedule: the change is kept in the checkpoint's config and commands).

    ``init`` starts a new run (no checkpoint yet) from a weights file (``load_policy``): its model and
    its minutes, step and commands carry on, the optimiser starts afresh (a weights file holds no Adam
    moments) and the instances come from ``config.seed`` (choose a seed the earlier run did not use).

    ``distance_bias``: a new run's policy has ``PolicyConfig.distance_bias`` (from ``init``: its weights,
    with the bias's alphas at 0, so it starts as that policy).

    ``dist``: this process's rank among several (``Distributed.from_environment``; default the single
    process). Every rank calls ``pretrain`` alike; rank 0 alone reads and writes the files and calls
    ``progress`` and ``log``; the state returned is rank 0's (the others' lack the learning curve)."""
    dist = dist or Distributed()
    out = Path(out)
    ckpt_path = Path(f"{out}.ckpt")
    valid_path = Path(f"{out}.valid.npz")
    say = log if dist.is_main else None
    if resume:
        doc = dist.from_main(lambda: load_checkpoint(ckpt_path))
        config = PretrainConfig(**doc["config"])
        policy = AttentionPolicy(PolicyConfig(**doc["policy_config"]))
        policy.load_state_dict(doc["model"])
        policy.to(dist.device)
        opt = adam(policy, config.learning_rate)
        opt.load_state_dict(doc["optimizer"])
        if learning_rate is not None:
            config = replace(config, learning_rate=learning_rate)
            for group in opt.param_groups:
                group["lr"] = learning_rate * group.get("lr_scale", 1.0)
        rng = np.random.default_rng()
        rng.bit_generator.state = doc["numpy_rng"]
        gen = torch.Generator()
        gen.set_state(doc["torch_rng"])
        state = TrainState(**doc["state"])
        meta = dict(doc.get("meta") or {})
        meta.setdefault("commands", []).append(command)
        if say:
            say(f"resumed {ckpt_path} at step {state.step}, {state.minutes:.3f} training minutes")
    else:
        config = config or PretrainConfig()
        torch.manual_seed(config.seed)
        state = TrainState()
        meta = {"commands": [command]}
        if init is not None:

            def read_init() -> tuple[dict, dict]:
                weights, init_meta = load_policy(init)
                return policy_document(weights), init_meta

            weights_doc, init_meta = dist.from_main(read_init)
            policy = policy_from_document(weights_doc, str(init))[0]
            if distance_bias and not policy.config.distance_bias:  # the learnt alphas start at 0
                grown = AttentionPolicy(replace(policy.config, distance_bias=True))
                missing, unexpected = grown.load_state_dict(policy.state_dict(), strict=False)
                assert not unexpected and all(name.startswith("alpha_") for name in missing)
                policy = grown
                meta["distance_bias_from"] = str(init)
            state.minutes = float(init_meta.get("minutes", 0.0))
            state.step = int(init_meta.get("step", 0))
            meta["commands"] = [*init_meta.get("commands", []), command]
            meta["init"] = str(init)
            config = replace(config, curriculum_origin=state.step)
        else:
            policy = AttentionPolicy(PolicyConfig(distance_bias=distance_bias))
        policy.to(dist.device)
        opt = adam(policy, config.learning_rate)
        rng = np.random.default_rng(config.seed)
        gen = torch.Generator()
        gen.manual_seed(config.seed)
    ranked = config.for_ranks(dist.world_size)
    if ranked is not config:
        if say and resume:
            say(f"the global batch is rounded up to a multiple of {ranked.batch_multiple} from now on")
        config = ranked
    valid = None
    if dist.is_main:
        if valid_path.exists():
            valid = ValidationSet.load(valid_path)
        else:
            if say:
                say(f"solving the validation set with the reference -> {valid_path}")
            valid = build_validation(valid_ks, valid_per_k, min_aspect=config.min_aspect)
            valid.save(valid_path)
    dist.barrier()
    trainer = Trainer(policy, opt, rng, gen, config, dist)

    def checkpoint() -> None:
        if dist.is_main:
            save_checkpoint(ckpt_path, _ckpt_document(policy, opt, rng, gen, state, config, meta))

    def validate() -> None:
        if dist.is_main:
            _validate(cpu_copy(policy), valid, state, out, config, meta, say)
        dist.barrier()

    if not state.curve:
        validate()
        checkpoint()
    last_valid = last_ckpt = state.minutes
    while state.minutes < minutes and (max_steps is None or state.step < max_steps):
        t0 = time.perf_counter()
        info = trainer.step(state.step)
        info["loss"], info["length"], seconds = dist.sync_step(
            info["loss"], info["length"], time.perf_counter() - t0
        )
        state.step += 1
        state.minutes += seconds / 60.0
        if progress and dist.is_main:
            progress(state, info)
        if state.minutes - last_valid >= config.validate_every_min or state.minutes >= minutes:
            validate()
            last_valid = state.minutes
        done = state.minutes >= minutes or (max_steps is not None and state.step >= max_steps)
        if state.minutes - last_ckpt >= config.checkpoint_every_min or done:
            checkpoint()
            last_ckpt = state.minutes
    return state


ALPHA_LR_SCALE = 100.0
"""The distance bias's alphas (``PolicyConfig.distance_bias``) learn at this multiple of the learning rate:
a handful of numbers that must travel from 0 to order 1, where Adam moves a weight by about the learning
rate a step (at 1e-4, 10,000 steps for 1)."""


def adam(policy: AttentionPolicy, learning_rate: float) -> torch.optim.Adam:
    """Adam over the policy: the alphas of the distance bias in their own group at ``ALPHA_LR_SCALE``."""
    alphas = [p for name, p in policy.named_parameters() if name.startswith("alpha_")]
    rest = [p for name, p in policy.named_parameters() if not name.startswith("alpha_")]
    if not alphas:
        return torch.optim.Adam(policy.parameters(), lr=learning_rate)
    return torch.optim.Adam(
        [
            {"params": rest, "lr": learning_rate, "lr_scale": 1.0},
            {"params": alphas, "lr": learning_rate * ALPHA_LR_SCALE, "lr_scale": ALPHA_LR_SCALE},
        ]
    )


def cpu_copy(policy: AttentionPolicy) -> AttentionPolicy:
    """The policy itself on the CPU, else a CPU copy of it (validation and weights files are CPU work)."""
    if all(p.device.type == "cpu" for p in policy.parameters()):
        return policy
    return copy.deepcopy(policy).cpu()


def _validate(
    policy: AttentionPolicy,
    valid: ValidationSet,
    state: TrainState,
    out: Path,
    config: PretrainConfig,
    meta: dict,
    log: Callable[[str], None] | None,
) -> None:
    """Measure the validation gaps, add them to the learning curve, keep the best weights in ``out``."""
    gaps = validation_gaps(policy, valid, config.validation_starts)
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
                "validation": f"{len(valid.reference)} instances, K {sorted(by_k)}, seed {VALIDATION_SEED}",
                "config": asdict(config),
                "commands": meta["commands"],
            },
        )
    if log:
        log(f"minutes {state.minutes:.2f} step {state.step} validation gap {point['gap']:.3f} % {by_k}")
