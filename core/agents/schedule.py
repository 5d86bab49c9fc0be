"""The annealed epsilon-greedy schedule (section 5.1, Fig. 3, Table 1).

``epsilon`` is the probability of acting *greedily* (from the network), as Table 1 defines it (0.9 at the
start). It grows by the factor ``epsilon_dis`` per decision, capped at 1. At the start of game round r of R
it restarts at ``1 - (1 - epsilon_0) * (R - r) / R``: the random-action probability restarts each phase at
a lower value (0.1, 0.08, ... for R = 5) and decays to 0 within the phase, so the last phase ends fully
greedy: the saw-tooth of Fig. 3.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class AnnealedEpsilon:
    """Greedy probability of one partner; mutable (the learner owning it changes ``growth`` on request)."""

    start: float
    """epsilon_0: greedy probability of the first phase."""
    growth: float
    """epsilon_dis: growth factor per decision."""
    rounds: int
    """R: number of phases (game rounds)."""
    value: float = 0.0

    def __post_init__(self) -> None:
        self.value = self.start

    def restart_value(self, round_index: int) -> float:
        """Greedy probability at the start of round ``round_index`` (0-based)."""
        remaining = max(self.rounds - round_index, 0) / self.rounds
        return min(1.0, 1.0 - (1.0 - self.start) * remaining)

    def restart(self, round_index: int) -> None:
        self.value = self.restart_value(round_index)

    def advance(self, decisions: int = 1) -> None:
        """Grow after ``decisions`` decisions."""
        self.value = min(1.0, self.value * self.growth**decisions)

    def state_dict(self) -> dict:
        """The schedule's state (``start`` and ``rounds`` are constructor arguments)."""
        return {"value": self.value, "growth": self.growth}

    def load_state_dict(self, state: dict) -> None:
        self.value = float(state["value"])
        self.growth = float(state["growth"])
