"""Pretraining on several processes: torchrun's environment, the process group, and what the ranks share.

``torchrun --nproc-per-node N -m core pretrain ...`` starts N processes with RANK, WORLD_SIZE, LOCAL_RANK,
MASTER_ADDR and MASTER_PORT in their environment; ``Distributed.from_environment`` reads them and joins the
process group (gloo on the CPU, NCCL on CUDA, where each rank uses ``cuda:LOCAL_RANK``). Without them, or
with WORLD_SIZE 1, it is the single process and every collective below is a no-op, so the training code
has one path.

Rank 0 (``is_main``) reads the files a run starts from and hands their contents to the others
(``from_main``), so every rank starts from the same state even where the nodes share no filesystem; it
alone writes files. ``sync_step`` sums a step's figures over the ranks and gives every rank rank 0's clock,
so that the decisions taken on the minutes (validate, checkpoint, stop) are the same on every rank.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import torch
import torch.distributed as dist

T = TypeVar("T")

ENV_VARS = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")


@dataclass
class Distributed:
    """Where this process stands among the ranks of one training (one rank of one, by default)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    joined: bool = False
    """Whether this process joined a process group (and must leave it: ``close``)."""

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @classmethod
    def from_environment(cls, device: str = "cpu", env: dict[str, str] | None = None) -> Distributed:
        """The ranks torchrun started (and the process group joined), or the single process.

        ``device`` is ``"cpu"`` or ``"cuda"``; CUDA needs ``torch.cuda.is_available()`` (else ValueError).
        """
        env = os.environ if env is None else env
        if device not in ("cpu", "cuda"):
            raise ValueError(f"--device must be cpu or cuda, got {device!r}")
        if device == "cuda" and not torch.cuda.is_available():
            raise ValueError("--device cuda: no CUDA device here (torch.cuda.is_available() is False)")
        world = _env_int(env, "WORLD_SIZE", 1)
        rank = _env_int(env, "RANK", 0)
        local_rank = _env_int(env, "LOCAL_RANK", 0)
        if world < 1 or not (0 <= rank < world) or local_rank < 0:
            raise ValueError(f"RANK={rank}, LOCAL_RANK={local_rank} and WORLD_SIZE={world} do not fit")
        if device == "cuda":
            if local_rank >= torch.cuda.device_count():
                raise ValueError(
                    f"LOCAL_RANK {local_rank} but only {torch.cuda.device_count()} CUDA devices here: "
                    "start at most one process per GPU (--nproc-per-node)"
                )
            dev = torch.device("cuda", local_rank)
            torch.cuda.set_device(dev)
        else:
            dev = torch.device("cpu")
        if world == 1:
            return cls(rank=0, world_size=1, local_rank=local_rank, device=dev)
        missing = [k for k in ENV_VARS if k not in env]
        if missing:
            raise ValueError(
                f"WORLD_SIZE={world} but {', '.join(missing)} not set: start the processes with torchrun"
            )
        dist.init_process_group(
            backend="nccl" if dev.type == "cuda" else "gloo",
            init_method="env://",
            rank=rank,
            world_size=world,
        )
        return cls(rank=rank, world_size=world, local_rank=local_rank, device=dev, joined=True)

    def close(self) -> None:
        """Leave the process group (nothing to do for the single process). Every rank first waits for the
        others at a barrier: rank 0 may still be writing the last checkpoint, and a rank that tore down its
        gloo connections then while rank 0 held them aborted ("terminate called without an active
        exception") on a loaded machine."""
        if self.joined and dist.is_initialized():
            if self.world_size > 1:
                with contextlib.suppress(RuntimeError):  # a peer already gone (it failed): leave anyway
                    dist.barrier()
            dist.destroy_process_group()
        self.joined = False

    def barrier(self) -> None:
        if self.world_size > 1:
            dist.barrier()

    def from_main(
        self, make: Callable[[], T], errors: tuple[type[BaseException], ...] = (ValueError, OSError)
    ) -> T:
        """``make()`` on rank 0, its value given to every rank; one of ``errors`` raised there is raised on
        every rank (same type, same message), so all of them stop together with the same one line."""
        if self.world_size == 1:
            return make()
        box: list[Any] = [None]
        if self.is_main:
            try:
                box[0] = ("value", make())
            except errors as e:
                box[0] = ("error", type(e), str(e))
        dist.broadcast_object_list(box, src=0, device=self.device if self.device.type == "cuda" else None)
        if box[0][0] == "error":
            error = box[0][1](box[0][2])
            error.relayed = not self.is_main  # rank 0 reports it; the others may stay quiet
            raise error
        return box[0][1]

    def sync_step(self, loss: float, length: float, seconds: float) -> tuple[float, float, float]:
        """(loss, mean length) averaged over the ranks' equal shards, and rank 0's wall seconds."""
        if self.world_size == 1:
            return loss, length, seconds
        t = torch.tensor(
            [loss, length, seconds if self.is_main else 0.0], dtype=torch.float64, device=self.device
        )
        dist.all_reduce(t)
        return float(t[0]) / self.world_size, float(t[1]) / self.world_size, float(t[2])

    def wrap(self, module: torch.nn.Module) -> torch.nn.Module:
        """``module`` on this rank's device, in DistributedDataParallel when there are several ranks (it
        averages the gradients over the ranks in the backward pass)."""
        module = module.to(self.device)
        if self.world_size == 1:
            return module
        from torch.nn.parallel import DistributedDataParallel

        ids = [self.device.index] if self.device.type == "cuda" else None
        return DistributedDataParallel(module, device_ids=ids)


def _env_int(env, name: str, default: int) -> int:
    text = env.get(name)
    if text is None or text == "":
        return default
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{name} must be an integer, got {text!r}") from None
