"""An attention NOP: the Kool et al. (2019) encoder-decoder trained and used as in POMO (Kwon et al. 2020).

The state is the map. A tour through the K current sinks is a tour through N points that starts and ends
at point 0: the base station (N = K + 1), or, for a GTSPLIB cycle with no base station, cluster 0's sink
(N = K, Model note 14). Each point's features are its coordinates, normalised into the unit square keeping
the aspect ratio, and a flag that marks point 0 (the base station, or the cycle's root). The encoder
(3 layers of multi-head attention and feed-forward, d = 128, 8 heads, 512 hidden, layer normalisation so a
batch of one instance works) embeds the points; the decoder points to the next point, with the visited
ones (and the start) masked out, so a revisit has probability zero. One policy serves every K.

POMO: rollouts of one instance start with every possible first move (or a subset of them) and share their
mean length as the REINFORCE baseline. Inference: those multi-starts times the 8 symmetries of the unit
square, greedy, batched, under ``torch.inference_mode``.

Point indices: ``points_for(scenario, heads)`` builds the (N, 2) points; ``order_from_tour`` maps a tour
of point indices back to the visiting order of clusters.
"""

from __future__ import annotations

import io
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

WEIGHTS_FORMAT = "uav-wsn-attention-policy"
WEIGHTS_VERSION = 1
LOGIT_CLIP = 10.0


class WeightsError(ValueError):
    """A policy weights file is missing, unreadable or not a policy of this project; one-line message."""


@dataclass(frozen=True)
class PolicyConfig:
    """Architecture of the attention policy (Kool et al. 2019's sizes)."""

    embed_dim: int = 128
    num_heads: int = 8
    num_layers: int = 3
    ff_hidden: int = 512
    distance_bias: bool = False
    """Add ``-alpha log2(N) d_ij`` to every attention score and pointer logit (Zhou et al. 2024's
    instance-conditioned adaptation, ICAM): d_ij is the distance in the unit square and alpha one learnt
    number per layer and head (0 at the start, so a policy fine-tuned from one without the bias starts as
    that policy). It lets the attention narrow to a point's neighbourhood as N grows (Model note 36)."""

    def __post_init__(self) -> None:
        if not isinstance(self.distance_bias, bool):
            raise ValueError(f"distance_bias must be true or false, got {self.distance_bias!r}")
        for name in ("embed_dim", "num_heads", "num_layers", "ff_hidden"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if self.embed_dim % self.num_heads:
            raise ValueError(
                f"embed_dim ({self.embed_dim}) must be a multiple of num_heads ({self.num_heads})"
            )


# --------------------------------------------------------------------------------------------- geometry


def normalise(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Points moved and scaled into the unit square, keeping the aspect ratio; returns (points, scale).

    ``scale`` is the factor applied (lengths in the unit square times 1 / scale are instance lengths).
    """
    p = np.asarray(points, dtype=np.float64)
    lo = p.min(axis=0)
    span = float((p.max(axis=0) - lo).max())
    scale = 1.0 / span if span > 0 else 1.0
    return (p - lo) * scale, scale


def symmetries(xy: torch.Tensor) -> torch.Tensor:
    """The 8 symmetries of the unit square applied to (B, N, 2) points: (8B, N, 2), symmetry-major."""
    x, y = xy[..., :1], xy[..., 1:]
    variants = [
        (x, y),
        (y, x),
        (1 - x, y),
        (x, 1 - y),
        (1 - x, 1 - y),
        (y, 1 - x),
        (1 - y, x),
        (1 - y, 1 - x),
    ]
    return torch.cat([torch.cat(v, dim=-1) for v in variants], dim=0)


def random_symmetry(xy: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
    """Each instance of (B, N, 2) under one of the 8 symmetries, drawn at random (training augmentation)."""
    b = xy.shape[0]
    pick = torch.randint(0, 8, (b,), generator=generator)
    return symmetries(xy).view(8, b, *xy.shape[1:])[pick, torch.arange(b)]


def tour_lengths(xy: torch.Tensor, tours: torch.Tensor) -> torch.Tensor:
    """Closed-tour lengths: (B, N, 2) points, (B, P, N-1) tours of points 1..N-1 from point 0 -> (B, P)."""
    b, p, _ = tours.shape
    zero = torch.zeros(b, p, 1, dtype=tours.dtype, device=tours.device)
    seq = torch.cat([zero, tours, zero], dim=2)  # (B, P, N+1)
    pts = xy.gather(1, seq.reshape(b, -1, 1).expand(-1, -1, 2)).view(b, p, -1, 2)
    return (pts[:, :, 1:] - pts[:, :, :-1]).norm(dim=-1).sum(-1)


def matrix_tour_lengths(d: torch.Tensor, tours: torch.Tensor) -> torch.Tensor:
    """Closed-tour lengths from a length matrix, where legs are not straight or not symmetric (a wind):
    (N, N) or (B, N, N) lengths from row to column between the points of ``points_for``, (B, P, N-1) tours
    from point 0 -> (B, P)."""
    b, p, _ = tours.shape
    zero = torch.zeros(b, p, 1, dtype=tours.dtype, device=tours.device)
    seq = torch.cat([zero, tours, zero], dim=2)  # (B, P, N+1)
    if d.dim() == 2:
        return d[seq[..., :-1], seq[..., 1:]].sum(-1)
    batch = torch.arange(b, device=tours.device)[:, None, None]
    return d[batch, seq[..., :-1], seq[..., 1:]].sum(-1)


def point_nodes(scenario: Any, heads: np.ndarray) -> np.ndarray:
    """The node indices (rows of ``Scenario.distance_matrix``) of the points of ``points_for``."""
    heads = np.asarray(heads, dtype=np.int64)
    return np.concatenate([[scenario.base_index], heads]) if scenario.has_base else heads


def points_for(scenario: Any, heads: np.ndarray) -> np.ndarray:
    """The (N, 2) points of the tour through ``heads``: the base station first (N = K + 1), or cluster 0's
    sink first for a cycle (N = K).

    Around no-fly zones the legs are not straight: the points are then placed where their straight
    distances best match the detoured ones (``metric_points``), so the policy, which sees positions only,
    plans for the lengths that are flown. An explicit-distance instance (GTSPLIB EXPLICIT or ATT; no base
    station) gets its points the same way from its weights, moved onto its positions where it has any."""
    if scenario.distance == "explicit":
        heads = np.asarray(heads, dtype=np.int64)
        return metric_points(scenario.distance_matrix[np.ix_(heads, heads)], scenario.positions[heads])
    sinks = scenario.positions[np.asarray(heads, dtype=np.int64)]
    pts = np.vstack([scenario.base_station[None, :], sinks]) if scenario.has_base else sinks
    if getattr(scenario, "no_fly", None) is None:
        return pts
    nodes = point_nodes(scenario, heads)
    return metric_points(scenario.ground.distance_matrix[np.ix_(nodes, nodes)], pts)


def metric_points(d: np.ndarray, near: np.ndarray) -> np.ndarray:
    """(N, 2) points whose straight distances best match the (N, N) lengths ``d`` (classical
    multidimensional scaling of its symmetric part), turned, flipped and moved onto ``near`` (orthogonal
    Procrustes) so they stay where the real points are. Straight lengths give the real points back."""
    n = len(d)
    if n < 3:
        return np.asarray(near, dtype=float)
    sq = ((d + d.T) / 2.0) ** 2
    j = np.eye(n) - 1.0 / n
    b = -0.5 * j @ sq @ j
    vals, vecs = np.linalg.eigh(b)
    top = np.argsort(vals)[::-1][:2]
    x = vecs[:, top] * np.sqrt(np.clip(vals[top], 0.0, None))
    target = np.asarray(near, dtype=float)
    mu = target.mean(axis=0)
    u, _, vt = np.linalg.svd(x.T @ (target - mu))
    return x @ (u @ vt) + mu


def order_from_tour(tour: np.ndarray, has_base: bool) -> np.ndarray:
    """Visiting order of clusters from a tour of points 1..N-1 (see ``points_for``)."""
    tour = np.asarray(tour, dtype=np.int64)
    if has_base:
        return tour - 1
    return np.concatenate([[0], tour])


def tour_from_order(order: np.ndarray, has_base: bool) -> np.ndarray:
    """The inverse of ``order_from_tour``: point indices 1..N-1 of a visiting order (cycles start at 0)."""
    order = np.asarray(order, dtype=np.int64)
    if has_base:
        return order + 1
    k = int(np.flatnonzero(order == 0)[0])
    return np.roll(order, -k)[1:]


# --------------------------------------------------------------------------------------------- network


class _EncoderLayer(nn.Module):
    def __init__(self, d: int, heads: int, ff: int) -> None:
        super().__init__()
        self.attn = nn.MultiheadAttention(d, heads, batch_first=True)
        self.norm1 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.ReLU(), nn.Linear(ff, d))
        self.norm2 = nn.LayerNorm(d)

    def forward(self, h: torch.Tensor, bias: torch.Tensor | None = None) -> torch.Tensor:
        """``bias``: optional (B * heads, N, N) added to the attention scores."""
        h = self.norm1(h + self.attn(h, h, h, need_weights=False, attn_mask=bias)[0])
        return self.norm2(h + self.ff(h))


@dataclass
class Encoded:
    """What the decoder needs of one batch of instances, computed once per batch."""

    emb: torch.Tensor  # (B, N, d) node embeddings
    glimpse_k: torch.Tensor  # (B, H, N, d/H)
    glimpse_v: torch.Tensor  # (B, H, N, d/H)
    logit_k: torch.Tensor  # (B, N, d)
    fixed_q: torch.Tensor  # (B, 1, d): the graph and start part of the query
    scaled_d: torch.Tensor | None = None  # (B, N, N) log2(N) x distances, with ``distance_bias``


@dataclass
class _DecodeBuffers:
    """What one rollout's inference decoding (``AttentionPolicy._inference_logits``) keeps from step to step.

    Masking by a boolean tensor (``masked_fill``) is tens of times slower on the CPU than adding a tensor
    of the same size, so the visited points are also kept as numbers: ``blocked`` is +inf at a visited
    point and +0 elsewhere, and ``x - blocked`` is the masked fill's result for every finite x (x - (+0) is
    x, signed zeros included; x - inf is -inf). Without the distance bias the glimpse takes ``closed``: -inf
    and +0, the additive mask the boolean one stands for in ``scaled_dot_product_attention``, as such.

    With the bias, the glimpse's additive mask, -alpha_h log2(N) d(last, j) for a free point j and -inf for
    a visited one, is a step's largest tensor, (B, H, P, N): it is written into ``attn``, allocated once,
    by one product. (-a) d is -(a d) bit for bit (rounding to nearest is symmetric under negation), and
    where every alpha_h is positive (``infinite_mask``) the mask goes into the distances first: d + blocked
    is d at a free point (distances are never -0) and +inf at a visited one, in (B, P, N) rows H times
    smaller, and (-alpha_h) inf is the -inf the masked fill writes. A zero or negative alpha_h would give NaN
    or +inf there, so such a policy is masked after the product, as ``logits`` does.
    """

    visited: torch.Tensor  # (B, P, N) bool: True = not allowed (updated in place by ``visit``)
    blocked: torch.Tensor  # (B, P, N): +inf where visited, +0 elsewhere
    row0: torch.Tensor  # (B, 1): b x N, where instance b's rows begin in its (B N, ...) flattened points
    closed: torch.Tensor | None = None  # (B, 1, P, N): -inf where visited, +0 elsewhere (no distance bias)
    neg_alpha: torch.Tensor | None = None  # (1, H, 1, 1): -alpha of the glimpse's heads
    infinite_mask: bool = False
    attn: torch.Tensor | None = None  # (B, H, P, N): the glimpse's mask, rewritten at every step

    @classmethod
    def create(cls, policy: AttentionPolicy, enc: Encoded, visited: torch.Tensor) -> _DecodeBuffers:
        """The buffers for decoding from ``visited`` (the start and the first moves), which they keep."""
        b, p, n = visited.shape
        dtype, device = enc.emb.dtype, enc.emb.device
        zeros = torch.zeros(b, p, n, dtype=dtype, device=device)
        blocked = zeros.masked_fill(visited, math.inf)
        row0 = torch.arange(0, b * n, n, device=device).unsqueeze(1)
        if enc.scaled_d is None:
            return cls(visited, blocked, row0, closed=zeros.masked_fill_(visited, -math.inf).unsqueeze(1))
        heads = policy.config.num_heads
        alpha = policy.alpha_glimpse
        attn = torch.empty(b, heads, p, n, dtype=dtype, device=device)
        return cls(visited, blocked, row0, None, -alpha.view(1, heads, 1, 1), bool((alpha > 0).all()), attn)

    def visit(self, points: torch.Tensor) -> None:
        """Mark the (B, P) points visited."""
        index = points.unsqueeze(-1)
        self.visited.scatter_(2, index, True)
        self.blocked.scatter_(2, index, math.inf)
        if self.closed is not None:
            self.closed.squeeze(1).scatter_(2, index, -math.inf)


class AttentionPolicy(nn.Module):
    """Encoder-decoder pointer network over N points with point 0 as the fixed start and end."""

    def __init__(self, config: PolicyConfig | None = None) -> None:
        super().__init__()
        self.config = config or PolicyConfig()
        d, h = self.config.embed_dim, self.config.num_heads
        self.embed = nn.Linear(3, d)  # x, y, start flag
        self.layers = nn.ModuleList(
            _EncoderLayer(d, h, self.config.ff_hidden) for _ in range(self.config.num_layers)
        )
        self.project_kv = nn.Linear(d, 3 * d, bias=False)
        self.project_fixed = nn.Linear(2 * d, d, bias=False)  # [graph mean, start]
        self.project_last = nn.Linear(d, d, bias=False)
        self.project_out = nn.Linear(d, d, bias=False)
        if self.config.distance_bias:  # one alpha per encoder layer and head, the glimpse's heads, the logit
            self.alpha_encoder = nn.Parameter(torch.zeros(self.config.num_layers, h))
            self.alpha_glimpse = nn.Parameter(torch.zeros(h))
            self.alpha_logit = nn.Parameter(torch.zeros(()))

    def encode(self, xy: torch.Tensor) -> Encoded:
        """(B, N, 2) normalised points (point 0 = the start) -> the decoder's cache."""
        b, n, _ = xy.shape
        flag = torch.zeros(b, n, 1, dtype=xy.dtype, device=xy.device)
        flag[:, 0] = 1.0
        emb = self.embed(torch.cat([xy, flag], dim=-1))
        scaled_d = None
        if self.config.distance_bias:
            scaled_d = math.log2(max(n, 2)) * torch.cdist(xy, xy)
        buffer = None
        for i, layer in enumerate(self.layers):
            bias = None
            if scaled_d is not None:
                heads = self.config.num_heads
                alpha = self.alpha_encoder[i].view(1, heads, 1, 1)
                if torch.is_grad_enabled():
                    bias = -(alpha * scaled_d.unsqueeze(1))
                else:  # (-a) d is -(a d) bit for bit (``_DecodeBuffers``): one pass, one buffer
                    bias = buffer = torch.mul(-alpha, scaled_d.unsqueeze(1), out=buffer)
                bias = bias.reshape(b * heads, n, n)
            emb = layer(emb, bias)
        d, heads = self.config.embed_dim, self.config.num_heads
        gk, gv, lk = self.project_kv(emb).chunk(3, dim=-1)
        split = lambda t: t.view(b, n, heads, d // heads).transpose(1, 2)  # noqa: E731
        fixed = self.project_fixed(torch.cat([emb.mean(dim=1), emb[:, 0]], dim=-1)).unsqueeze(1)
        return Encoded(
            emb=emb, glimpse_k=split(gk), glimpse_v=split(gv), logit_k=lk, fixed_q=fixed, scaled_d=scaled_d
        )

    def logits(
        self, enc: Encoded, last: torch.Tensor, mask: torch.Tensor, adapter: nn.Module | None = None
    ) -> torch.Tensor:
        """Masked, clipped pointer logits (B, P, N) from the last points (B, P) and ``mask`` (B, P, N) where
        True = not allowed."""
        b, p = last.shape
        d, heads = self.config.embed_dim, self.config.num_heads
        h_last = enc.emb.gather(1, last.unsqueeze(-1).expand(-1, -1, d))
        q = (enc.fixed_q + self.project_last(h_last)).view(b, p, heads, d // heads).transpose(1, 2)
        d_last = None
        if enc.scaled_d is not None:  # (B, P, N): log2(N) x the distances from the last points
            d_last = enc.scaled_d.gather(1, last.unsqueeze(-1).expand(-1, -1, enc.scaled_d.shape[-1]))
            attn = -(self.alpha_glimpse.view(1, heads, 1, 1) * d_last.unsqueeze(1))
            attn = attn.masked_fill(mask.unsqueeze(1), float("-inf"))
        else:
            attn = ~mask.unsqueeze(1)
        glimpse = F.scaled_dot_product_attention(q, enc.glimpse_k, enc.glimpse_v, attn_mask=attn)
        glimpse = self.project_out(glimpse.transpose(1, 2).reshape(b, p, d))
        if adapter is not None:
            glimpse = glimpse + adapter(glimpse)
        u = torch.matmul(glimpse, enc.logit_k.transpose(1, 2)) / math.sqrt(d)
        if d_last is not None:
            u = u - self.alpha_logit * d_last
        return (LOGIT_CLIP * torch.tanh(u)).masked_fill(mask, float("-inf"))

    def _inference_logits(
        self, enc: Encoded, last: torch.Tensor, adapter: nn.Module | None, buffers: _DecodeBuffers
    ) -> torch.Tensor:
        """``logits``' numbers, bit for bit, with autograd off and the mask kept in ``buffers``.

        The same operations on the same operands in the same layouts, less the copies and the boolean
        masking: rows are taken by ``index_select`` (``gather``'s gradient adds up differently, so
        ``logits`` keeps it), the glimpse's mask is written into one buffer per rollout and the elementwise
        steps run in place (``_DecodeBuffers``). The inference decoding spends its time here. Matrix
        products keep their shapes: BLAS rounds a row of a product with few rows differently, so nothing
        is computed once for all N points and gathered instead (``project_last`` of the embeddings)."""
        b, p = last.shape
        n = enc.emb.shape[1]
        d, heads = self.config.embed_dim, self.config.num_heads
        rows = (last + buffers.row0).view(-1)
        h_last = enc.emb.reshape(b * n, d).index_select(0, rows).view(b, p, d)
        q = (enc.fixed_q + self.project_last(h_last)).view(b, p, heads, d // heads).transpose(1, 2)
        d_logit = None
        if enc.scaled_d is not None:
            d_last = enc.scaled_d.reshape(b * n, n).index_select(0, rows).view(b, p, n)
            d_logit = self.alpha_logit * d_last  # before the mask: tanh is twice as slow with infinities in u
            if buffers.infinite_mask:
                masked = d_last.add_(buffers.blocked).unsqueeze(1)
                attn = torch.mul(buffers.neg_alpha, masked, out=buffers.attn)
            else:
                attn = torch.mul(buffers.neg_alpha, d_last.unsqueeze(1), out=buffers.attn)
                attn.masked_fill_(buffers.visited.unsqueeze(1), float("-inf"))
        else:
            attn = buffers.closed
        glimpse = F.scaled_dot_product_attention(q, enc.glimpse_k, enc.glimpse_v, attn_mask=attn)
        glimpse = self.project_out(glimpse.transpose(1, 2).reshape(b, p, d))
        if adapter is not None:
            glimpse = glimpse + adapter(glimpse)
        u = torch.matmul(glimpse, enc.logit_k.transpose(1, 2)).div_(math.sqrt(d))
        if d_logit is not None:
            u.sub_(d_logit)
        return u.tanh_().mul_(LOGIT_CLIP).sub_(buffers.blocked)

    def rollout(
        self,
        enc: Encoded,
        first: torch.Tensor,
        greedy: bool = False,
        temperature: float = 1.0,
        actions: torch.Tensor | None = None,
        adapter: nn.Module | None = None,
        generator: torch.Generator | None = None,
        noise: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Decode P tours per instance from the given first moves (B, P) in 1..N-1.

        ``actions`` (B, P, N-1) teacher-forces whole tours (their first column must equal ``first``).
        Sampling draws each move with ``torch.multinomial`` from ``generator``, or, given ``noise``
        (B, P, N-2) uniforms in [0, 1), one per sampled move, by the inverse CDF of the move's
        distribution at that row's own uniform: any rows of a batch then sample exactly as they do in the
        whole batch (multinomial's draws depend on the batch), which lets ranks that each decode a slice of
        one batch follow the whole batch's random choices (``core.training.pretrain``).
        Returns (tours (B, P, N-1) of points 1..N-1, summed log-probabilities (B, P) of moves 2..N-1).
        """
        b, p = first.shape
        n = enc.emb.shape[1]
        if noise is not None and tuple(noise.shape) != (b, p, max(n - 2, 0)):
            raise ValueError(f"noise must have shape {(b, p, max(n - 2, 0))}, got {tuple(noise.shape)}")
        # Without autograd (inference, the greedy tours) the same numbers come faster (``_inference_logits``)
        # and the mask is updated in place; with it, ``logits`` (whose backward keeps every step's mask).
        fast = not torch.is_grad_enabled()
        visited = torch.zeros(b, p, n, dtype=torch.bool, device=first.device)
        visited[:, :, 0] = True
        visited = visited.scatter(2, first.unsqueeze(-1), True)
        buffers = _DecodeBuffers.create(self, enc, visited) if fast else None
        last = first
        steps = [first]
        logp = torch.zeros(b, p, dtype=enc.emb.dtype, device=first.device)
        for t in range(1, n - 1):
            if fast:
                logits = self._inference_logits(enc, last, adapter, buffers)
            else:
                logits = self.logits(enc, last, visited, adapter)
            # x / 1 is x exactly: temperature 1 (greedy, and the policy's own distribution) skips a pass
            lp = torch.log_softmax(logits if temperature == 1.0 else logits / temperature, dim=-1)
            if actions is not None:
                a = actions[:, :, t]
            elif greedy:
                a = lp.argmax(dim=-1)
            elif noise is not None:
                a = inverse_cdf_sample(lp.exp(), noise[:, :, t - 1])
            else:
                a = torch.multinomial(lp.exp().view(b * p, n), 1, generator=generator).view(b, p)
            logp = logp + lp.gather(2, a.unsqueeze(-1)).squeeze(-1)
            if fast:
                buffers.visit(a)
            else:
                visited = visited.scatter(2, a.unsqueeze(-1), True)
            last = a
            steps.append(a)
        return torch.stack(steps, dim=2), logp


def inverse_cdf_sample(probs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """One index per row of ``probs`` (..., N) (not necessarily normalised) at the uniforms ``u`` (...) in
    [0, 1): the first index whose cumulative probability exceeds u times the row's sum, so an index of
    probability zero is never drawn (rounding at the top end falls back to the row's last possible one)."""
    cdf = probs.cumsum(dim=-1)
    pick = torch.searchsorted(cdf, (u * cdf[..., -1]).unsqueeze(-1), right=True).squeeze(-1)
    n = probs.shape[-1]
    last_possible = n - 1 - (probs > 0).flip(-1).to(torch.int8).argmax(dim=-1)
    return torch.minimum(pick, last_possible)


FULL_STARTS = 100
"""Up to this many first moves (K <= 100 clusters with a base) the greedy multi-start tries them all."""


def greedy_starts(n: int) -> int | None:
    """First moves of the greedy multi-start over N points: all of them (None) up to ``FULL_STARTS``, then
    fewer, so the decoding's starts x N^2 stays about that of N = 101 with all 100 (at least 16)."""
    if n - 1 <= FULL_STARTS:
        return None
    return max(16, round(FULL_STARTS * ((FULL_STARTS + 1) / n) ** 2))


def all_starts(batch: int, n: int, max_starts: int | None = None) -> torch.Tensor:
    """(B, N-1) first moves 1..N-1 for every instance: POMO's multi-start; with ``max_starts`` below N-1,
    that many of them, evenly spread over 1..N-1."""
    first = torch.arange(1, n).expand(batch, -1)
    if max_starts is not None and max_starts < n - 1:
        first = first[:, torch.linspace(0, n - 2, max(1, max_starts)).round().long().unique()]
    return first.contiguous()


# --------------------------------------------------------------------------------------------- inference


@torch.inference_mode()
def policy_tour(
    policy: AttentionPolicy,
    points: np.ndarray,
    augment: bool = True,
    adapter: nn.Module | None = None,
    legs: np.ndarray | None = None,
    max_starts: int | None = None,
) -> tuple[np.ndarray, float]:
    """The best greedy tour over every first move (and the 8 symmetries when ``augment``), batched.

    Args:
        points: (N, 2) with N >= 2; point 0 is the start and end (see ``points_for``).
        legs: optional (N, N) lengths between the points, from row to column, where legs are not straight
            or not symmetric (a wind, no-fly zones): the best of the greedy tours is chosen by them.
        max_starts: at most this many first moves, evenly spread over 1..N-1 (default: all of them); the
            decoding costs starts x N^2.
    Returns:
        (tour (N-1,) of points 1..N-1, its length in the points' own unit, or by ``legs``).
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n < 2:
        raise ValueError(f"a tour needs at least 2 points, got {n}")
    if n == 2:
        return np.array([1]), float(2 * np.linalg.norm(pts[1] - pts[0]))
    xy, scale = normalise(pts)
    xy = torch.as_tensor(xy, dtype=torch.float32).unsqueeze(0)
    if augment:
        xy = symmetries(xy)
    enc = policy.encode(xy)
    first = all_starts(xy.shape[0], n, max_starts)
    tours, _ = policy.rollout(enc, first, greedy=True, adapter=adapter)
    if legs is not None:
        d = torch.as_tensor(np.asarray(legs, dtype=np.float64))
        lengths = matrix_tour_lengths(d, tours)
    else:
        lengths = tour_lengths(xy, tours)
    best = int(lengths.argmin())
    tour = tours.view(-1, n - 1)[best].numpy().astype(np.int64)
    seq = np.concatenate([[0], tour, [0]])
    if legs is not None:
        return tour, float(np.asarray(legs)[seq[:-1], seq[1:]].sum())
    return tour, float(np.linalg.norm(pts[seq[1:]] - pts[seq[:-1]], axis=1).sum())


# --------------------------------------------------------------------------------------------- weights


def policy_document(policy: AttentionPolicy, meta: dict | None = None) -> dict:
    """What a weights file holds: format, version, architecture, tensors and free-form metadata."""
    return {
        "format": WEIGHTS_FORMAT,
        "version": WEIGHTS_VERSION,
        "config": asdict(policy.config),
        "state_dict": {k: v.detach().clone() for k, v in policy.state_dict().items()},
        "meta": dict(meta or {}),
    }


def save_policy(policy: AttentionPolicy, path: str | Path, meta: dict | None = None) -> None:
    """Write a weights file atomically."""
    from core.atomic import write_bytes_atomic

    buf = io.BytesIO()
    torch.save(policy_document(policy, meta), buf)
    write_bytes_atomic(path, buf.getvalue())


def policy_from_document(doc: Any, source: str = "weights") -> tuple[AttentionPolicy, dict]:
    """Build the policy of a weights document; ``WeightsError`` names the problem."""
    if not isinstance(doc, dict) or doc.get("format") != WEIGHTS_FORMAT:
        raise WeightsError(f"{source}: not an attention policy weights file")
    if doc.get("version") != WEIGHTS_VERSION:
        raise WeightsError(f"{source}: weights version {doc.get('version')!r}, expected {WEIGHTS_VERSION}")
    try:
        policy = AttentionPolicy(PolicyConfig(**doc["config"]))
        policy.load_state_dict(doc["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise WeightsError(f"{source}: the weights do not fit the policy ({first})") from None
    policy.eval()
    return policy, dict(doc.get("meta") or {})


def load_policy(path: str | Path) -> tuple[AttentionPolicy, dict]:
    """Read a weights file; returns (policy in eval mode, metadata). Raises ``WeightsError`` (one line)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise WeightsError(f"{p}: cannot read the policy weights ({e.strerror or e})") from None
    try:
        doc = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - torch raises many kinds on a damaged file
        first = str(e).strip().splitlines()[0][:120] if str(e).strip() else type(e).__name__
        raise WeightsError(f"{p}: not a readable policy weights file ({first})") from None
    return policy_from_document(doc, str(p))
