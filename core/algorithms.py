"""The algorithms, listed once: every list of names, label and check in the code reads this registry.

Four deep-RL algorithms (section 5.1 of the paper): the game framework with DQN or Dueling learners
("gf-dqn", "gf-dueling": the CHP chooses the sinks and the NOP the order) and their baselines ("dqn",
"dueling": the NOP alone, the sinks fixed to the central nodes); and "reference", PyVRP's near-optimal route
for the same problem (``core.routing.reference``). Beyond the paper: "gf-attention", the game with the
attention NOP (``core.agents.attention_nop``: a policy pretrained across WSN instances, fine-tuned in each
NOP phase) and the same Dueling CHP, and "attention", that policy with no training at all (zero-shot).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from core.model.params import AgentParams, GameParams, attention_nop_defaults, chp_defaults, nop_defaults

AlgorithmKind = Literal["rl", "reference", "zero-shot"]


@dataclass(frozen=True)
class Algorithm:
    """One algorithm a solve, an experiment or the dashboard can run."""

    name: str
    """The name on the command line and in result documents ("gf-dueling")."""
    label: str
    """The name as the paper writes it ("G-F Dueling")."""
    kind: AlgorithmKind
    """"rl": a ``StackelbergGame`` trains; "reference": the classical PyVRP search; "zero-shot": the
    pretrained attention policy plans with no training (``core.agents.attention_nop.zero_shot``)."""
    plays_chp: bool = False
    """The CHP chooses the sinks (the game framework); False: the sinks stay the central nodes."""
    dueling: bool = False
    """Dueling networks (value + advantage) instead of plain DQN."""
    nop: Literal["dqn", "attention"] = "dqn"
    """The NOP: the paper's (Dueling) DQN, or the pretrained attention policy fine-tuned per instance."""
    game_defaults: tuple[tuple[str, Any], ...] = ()
    """``GameParams`` fields whose default differs for this algorithm (Model notes 28-29: gf-attention's
    short CHP phases and the learners' look-ahead); the paper's algorithms have none."""
    chp_changes: tuple[tuple[str, Any], ...] = ()
    """``AgentParams`` fields of the CHP that differ from Table 1 for this algorithm (Model note 28:
    gf-attention's smaller CHP batch); the paper's algorithms have none."""
    local_search_defaults: tuple[tuple[str, Any], ...] = ()
    """More of them, for games with local search only (Model notes 28-29: gf-attention's CHP phases are
    shorter still, and its learners' look-ahead is off, when the local search's own look-ahead finishes the
    CHP's answer)."""

    chp_networks: tuple[str, ...] = ("paper",)
    """The CHP networks a game of this algorithm may use (``GameParams.chp_network``; Model note 35: the
    map CHP is gf-attention's only)."""

    @property
    def is_rl(self) -> bool:
        return self.kind == "rl"

    def chp_defaults(self) -> AgentParams | None:
        """Table 1's CHP agent for this algorithm, with its ``chp_changes`` (None: no CHP plays)."""
        return self.game_chp() if self.plays_chp else None

    def game_chp(self) -> AgentParams:
        """The CHP agent a game of this algorithm is built with; the baselines' too (their sinks stay the
        central nodes, but the game keeps its ε schedule)."""
        return dataclasses.replace(chp_defaults(self.dueling), **dict(self.chp_changes))

    def game_params(self, **changes: Any) -> GameParams:
        """The game's parameters for this algorithm: ``GameParams``' defaults, this algorithm's own (with
        its local-search ones when the game has local search), then ``changes``."""
        defaults = dict(self.game_defaults)
        if changes.get("local_search", GameParams.local_search):
            defaults.update(self.local_search_defaults)
        return self.check_game(GameParams(**{**defaults, **changes}))

    def check_game(self, params: GameParams) -> GameParams:
        """``params`` if this algorithm can play them, else ValueError in one line (the map CHP)."""
        if params.chp_network not in self.chp_networks:
            allowed = ", ".join(a.name for a in ALGORITHMS.values() if params.chp_network in a.chp_networks)
            raise ValueError(
                f"chp_network {params.chp_network!r} (--chp {params.chp_network}) is only for {allowed}, "
                f"not {self.name}"
            )
        return params

    def nop_defaults(self) -> AgentParams:
        """Table 1's NOP agent for this algorithm (the attention NOP: its fine-tuning defaults)."""
        return attention_nop_defaults() if self.nop == "attention" else nop_defaults(self.dueling)


ALGORITHMS: dict[str, Algorithm] = {
    a.name: a
    for a in (
        Algorithm("gf-dqn", "G-F DQN", "rl", plays_chp=True, dueling=False),
        Algorithm("gf-dueling", "G-F Dueling", "rl", plays_chp=True, dueling=True),
        Algorithm("dqn", "DQN", "rl", plays_chp=False, dueling=False),
        Algorithm("dueling", "Dueling", "rl", plays_chp=False, dueling=True),
        Algorithm(
            "gf-attention",
            "G-F Attention",
            "rl",
            plays_chp=True,
            dueling=True,
            nop="attention",
            chp_changes=(("batch_size", 128),),
            game_defaults=(("chp_patience", 20), ("chp_max_epochs", 100), ("reply_lookahead", 4)),
            local_search_defaults=(("chp_max_epochs", 50), ("reply_lookahead", 0)),
            chp_networks=("paper", "map"),
        ),
        Algorithm("attention", "Attention (zero-shot)", "zero-shot"),
        Algorithm("reference", "Reference (PyVRP)", "reference"),
    )
}
"""Every algorithm by name, in the order the CLI lists them."""

RL_ALGORITHMS = tuple(name for name, a in ALGORITHMS.items() if a.is_rl)
"""The algorithms a ``StackelbergGame`` plays."""

GAME_ALGORITHMS = ("gf-dueling", "gf-dqn", "gf-attention")
"""The games in which the CHP plays, the default first: what the dashboard offers."""

ALGORITHM_LABELS = {name: a.label for name, a in ALGORITHMS.items()}
"""Name -> label, for tables and figures."""


def algorithm(name: str, *, rl: bool = False) -> Algorithm:
    """The registered algorithm ``name`` (``rl``: one a game plays); else ValueError in one line."""
    names = RL_ALGORITHMS if rl else tuple(ALGORITHMS)
    if name not in names:
        raise ValueError(f"algo must be one of {', '.join(names)}, got {name!r}")
    return ALGORITHMS[name]
