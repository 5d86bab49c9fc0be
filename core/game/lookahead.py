"""The leader's look-ahead at the end of a CHP phase: candidate sink sets priced by the follower's reply.

Two searches, one per kind of game, each played a share per call of ``StackelbergGame.step`` (no epoch of
its own), so that a command such as Pause is applied between two calls and a checkpoint taken between them
continues exactly:

- ``SinkLookahead`` (with local search, Model note 15): each candidate sink set the CHP's phase met is
  priced by the NOP's polished reply (2-opt and Or-opt on the current order, then the exact best sinks for
  that order); with launch sites each is also polished sortie by sortie.
- ``ReplyLookahead`` (the learners alone with the attention NOP, Model note 29): sink moves proposed by the
  choosers' Q-values, each priced by the attention policy's reply.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.agents.attention_nop import AttentionNOP
from core.agents.chp import ClusterHeadProcessor
from core.routing.localsearch import best_heads, improve_order
from core.routing.objective import RouteObjective
from core.routing.sortie_search import polish_sorties

Entry = tuple[float, np.ndarray, np.ndarray]
"""(cost, heads, order): a route and its cost by the game's objective."""

REPLY_CHOICES = 3
"""Other sinks each chooser proposes, by its Q-values, in the learners' look-ahead (Model note 29)."""
REPLY_PROPOSALS = 128
"""At most this many of them per look-ahead step (those with the largest Q advantage): K <= 32 keeps all."""
ANTICIPATION_STEP_S = 0.25
"""The local search's look-ahead prices its candidates for about this long per call of ``step`` (at 100
clusters all of them take about 10 s), so that a command (a Pause) is applied between two calls. The
split does not change the result: the candidates are priced in the same order either way."""


def exact_sinks(objective: RouteObjective, order: np.ndarray) -> np.ndarray:
    """(K,) the exact best sinks for ``order`` among the radio-range candidates, with the sensor term."""
    o = objective
    return best_heads(o.scenario, order, candidates=o.mask if o.restricted else None, node_cost=o.node_cost_m)


def sortie_reply(
    objective: RouteObjective, heads: np.ndarray, order: np.ndarray, cuts: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """With launch sites, the route polished sortie by sortie (``core.routing.sortie_search``): the sinks
    that make the base's tour shortest need not suit the sites that fly them. Else the route as given.
    ``cuts=False``: without cutting sortie loops in two (the look-ahead's many candidates; the phase's
    answer gets them)."""
    if objective.scenario.num_sites <= 1:
        return heads, order
    heads, order, _ = polish_sorties(objective, heads, order, cuts=cuts)
    return heads, order


def repriced(objective: RouteObjective, entry: Entry) -> Entry:
    """A (cost, heads, order) entry with its cost by ``objective``."""
    _, heads, order = entry
    return objective.cost(heads, order, objective.scenario.tour_length(heads, order)), heads, order


@dataclass
class SinkLookahead:
    """The local search's look-ahead: the candidate sink sets still to price, in order, and the best so far.

    Attributes:
        queue: candidate sink sets, (K,) each, the exact best sinks for the current order first.
        best: the cheapest (cost, heads, order) priced so far (the phase's best at the start).
        tour: with launch sites, the shortest tour from the base met so far (length, heads, order), which is
            also polished with cuts at the end; None until one is met.
    """

    queue: list[np.ndarray]
    best: Entry
    tour: Entry | None = None

    def price(self, objective: RouteObjective, order: np.ndarray) -> bool:
        """Price candidates for about ``ANTICIPATION_STEP_S``, each from ``order``; True once none is left."""
        s = objective.scenario
        best = self.best
        deadline = time.perf_counter() + ANTICIPATION_STEP_S
        while self.queue:
            polished = improve_order(s.head_distances(self.queue.pop(0)), order, s.has_base)
            heads = exact_sinks(objective, polished)
            if s.num_sites > 1:  # the shortest tour from the base is also polished with cuts at the end
                length = s.tour_length(heads, polished)
                if self.tour is None or length < self.tour[0]:
                    self.tour = (length, heads, polished)
                heads, polished = sortie_reply(objective, heads, polished, cuts=False)
            length = s.tour_length(heads, polished)
            if objective.lower_bound(heads, length) < best[0]:
                cost = objective.cost(heads, polished, length)
                if cost < best[0] - 1e-9 * best[0]:
                    best = (cost, heads, polished)
            if time.perf_counter() >= deadline:
                break
        self.best = best
        return not self.queue

    def answer(self, objective: RouteObjective) -> Entry:
        """The CHP's answer once every candidate is priced: with launch sites the best and the shortest tour
        are polished sortie by sortie with cuts and moves too (polishing never costs more)."""
        best = self.best
        if objective.scenario.num_sites > 1:
            starts = [(best[1], best[2])] + ([self.tour[1:]] if self.tour is not None else [])
            for heads, order in starts:
                heads, order = sortie_reply(objective, heads, order)
                cost = objective.cost(heads, order, objective.scenario.tour_length(heads, order))
                if cost <= best[0]:
                    best = (cost, heads, order)
        return best

    def reprice(self, objective: RouteObjective) -> None:
        """A new objective (UAV, height, sensor weight): the best so far priced by it."""
        self.best = repriced(objective, self.best)

    def state_dict(self) -> dict[str, Any]:
        """The search's state as plain values (the checkpoint's ``anticipation`` entry)."""
        state: dict[str, Any] = {"queue": self.queue, "best": self.best}
        if self.tour is not None:
            state["tour"] = self.tour
        return state

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SinkLookahead:
        return cls(queue=state["queue"], best=state["best"], tour=state.get("tour"))


@dataclass
class ReplyLookahead:
    """The learners' look-ahead (Model note 29): ``steps`` of it played so far."""

    steps: int = 0

    def propose(
        self, objective: RouteObjective, chp: ClusterHeadProcessor, nop: AttentionNOP, phase_best: Entry
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """One step: from the phase's answer every chooser proposes its ``REPLY_CHOICES`` best other sinks by
        its Q-values (one cluster moves per proposal), the attention policy orders every proposal, and the
        cheapest reply that beats the answer is returned as (heads, order, length); None if none did."""
        self.steps += 1
        s = objective.scenario
        cost, heads, _ = phase_best
        moves = chp.ranked_moves(heads, REPLY_CHOICES, REPLY_PROPOSALS)
        if not moves:
            return None
        proposals = np.repeat(heads[None], len(moves), axis=0)
        for b, (cluster, node) in enumerate(moves):
            proposals[b, cluster] = node
        best = None
        for h, o in zip(proposals, nop.replies(proposals)):
            length = s.tour_length(h, o)
            if objective.lower_bound(h, length) >= cost:
                continue
            c = objective.cost(h, o, length)
            if c < cost - 1e-9 * cost:
                cost, best = c, (h, o, length)
        return best
