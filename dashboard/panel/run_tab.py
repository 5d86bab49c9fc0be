"""The Run tab: Start / Pause / Resume / Step / Reset, and the settings that apply on Reset."""

from __future__ import annotations

import dataclasses

import viser

from core.algorithms import ALGORITHM_LABELS, GAME_ALGORITHMS, algorithm
from core.game.events import PlayOn, StepRound
from core.model.params import AgentParams, GameParams
from dashboard.panel.controller import Controller
from dashboard.panel.fields import FieldGroup, TypedField
from dashboard.panel.widgets import Feedback
from dashboard.texts import format_rate
from dashboard.training import GameSettings

PLAY_ON_HINT = (
    "A finished game trains one more game round past its budget: the NOP epoch budget grows by its share per "
    "round (budget / rounds). The same learners, replay memories and best route go on, and the round is "
    "played as a game built with the larger budget plays it (its ε restart, NOP share and end). A game that "
    "stopped at a Nash equilibrium plays on from a perturbed copy of its best route. A recorded game goes on "
    "in a new run folder. The Run tab's fields (what Reset builds) stay as they are."
)
"""The Play on button's hint: what playing on does (``core.game.events.PlayOn``)."""


class RunTab:
    """Buttons that drive the game and the run settings (algorithm, seed, budget, rounds, two switches)."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback) -> None:
        self.app = app
        self.feedback = feedback
        settings = app.settings
        self.start: viser.GuiButtonHandle = gui.add_button(
            "Start", color="green", icon=viser.Icon.PLAYER_PLAY
        )
        self.pause: viser.GuiButtonHandle = gui.add_button(
            "Pause", color="yellow", icon=viser.Icon.PLAYER_PAUSE
        )
        self.resume: viser.GuiButtonHandle = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
        self.step_round: viser.GuiButtonHandle = gui.add_button(
            "Step one game round", icon=viser.Icon.PLAYER_SKIP_FORWARD
        )
        self.play_on_round: viser.GuiButtonHandle = gui.add_button(
            "Play on one more round", icon=viser.Icon.PLAYER_TRACK_NEXT, hint=PLAY_ON_HINT
        )
        self.reset: viser.GuiButtonHandle = gui.add_button("Reset", color="red", icon=viser.Icon.REFRESH)
        self.start.on_click(lambda e: app.start())
        self.pause.on_click(lambda e: self._unless_finished(e, "pause", app.pause))
        self.resume.on_click(lambda e: self._unless_finished(e, "resume", app.resume))
        self.step_round.on_click(lambda e: app.post(StepRound()))
        self.play_on_round.on_click(self._on_play_on)
        self.reset.on_click(self._on_reset)

        self.algo: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Algorithm",
            [ALGORITHM_LABELS[a] for a in GAME_ALGORITHMS],
            initial_value=ALGORITHM_LABELS[settings.algo],
        )
        self.algo.on_update(feedback.guarded(self._on_algo))
        self.group = FieldGroup(feedback, commit_hint="Enter or Reset applies them")
        self.seed: TypedField[int] = self.group.add(
            gui, "seed", "Seed", int(settings.seed), self._apply_seed, integer=True
        )
        self.nop_epochs: TypedField[int] = self.group.add(
            gui,
            "nop_epochs",
            "NOP epoch budget",
            int(settings.game.nop_epochs),
            lambda v: self._apply_game(nop_epochs=v),
            integer=True,
        )
        self.rounds: TypedField[int] = self.group.add(
            gui,
            "rounds",
            "Game rounds",
            int(settings.game.rounds),
            lambda v: self._apply_game(rounds=v),
            integer=True,
        )
        self.local_search: viser.GuiCheckboxHandle = gui.add_checkbox(
            "Local search",
            bool(settings.game.local_search),
            hint="Finish each partner's answer by 2-opt/Or-opt and exact sinks "
            "(off: the learners alone; G-F Attention's CHP then looks ahead by the NOP's reply)",
        )
        self.play_on: viser.GuiCheckboxHandle = gui.add_checkbox(
            "Play on after an equilibrium",
            bool(settings.game.restart_at_equilibrium),
            hint="Restart from a perturbed copy of the best route while budget is left "
            "(off: stop at the first)",
        )
        for handle in (self.local_search, self.play_on):
            handle.on_update(feedback.guarded(self._on_switch))
        gui.add_markdown(
            "Algorithm, seed, budget, rounds and the two switches apply on **Reset** "
            "(or Start after the end)."
        )
        self.group.add_lines(gui, apply_button=False)
        self.on_lr_defaults: list = []
        """Called with the new NOP learning rate when the algorithm changes it (the Learning tab shows it)."""
        self.on_algo: list = []
        """Called (no arguments) after the algorithm changed the agents' settings."""

    @property
    def message(self) -> viser.GuiMarkdownHandle:
        assert self.group.message is not None
        return self.group.message

    def _finished(self) -> bool:
        snap = self.app.latest
        return snap is not None and snap.done and snap.error is None

    def _unless_finished(self, event: viser.GuiEvent, verb: str, act) -> None:
        """Pause or Resume; a finished game has nothing to pause or resume, and the line says what does (a
        notification too: the Run tab's line is below the fold at 1280 x 720)."""
        if not self._finished():
            act()
            return
        self.feedback.report(
            self.message,
            f"The game has finished: there is nothing to {verb}. Reset starts a new game; "
            "Play on one more round trains on past the budget.",
            event,
        )

    def _on_play_on(self, event: viser.GuiEvent) -> None:
        snap = self.app.latest
        if snap is None or snap.error is not None:
            self.feedback.report(self.message, "Play on: no game to play on; Reset starts a new one", event)
            return
        if not snap.done:
            self.feedback.report(
                self.message,
                f"Play on applies once the game has finished (it is in game round {snap.round + 1} of "
                f"{snap.params.rounds}); Pause and Resume stop and go on",
                event,
            )
            return
        share = max(1, snap.params.nop_epochs // snap.params.rounds)
        self.app.post(PlayOn(1))
        self.feedback.report(
            self.message,
            f"Playing on: game round {snap.params.rounds + 1}, NOP epoch budget {snap.params.nop_epochs} → "
            f"{snap.params.nop_epochs + share} (the fields keep what Reset builds).",
            event,
            error=False,
        )

    def _on_reset(self, event: viser.GuiEvent) -> None:
        if not self.group.commit(list(self.group.fields.values()), event):
            return  # a refused draft: the message names it, the game is untouched
        self.message.content = ""
        self.app.reset()

    def _apply_seed(self, seed: int) -> str:
        if seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed}")
        self.app.update_settings(seed=seed)
        return f"seed = {seed}: applies on Reset."

    def _apply_game(self, **changes: int) -> str:
        game = dataclasses.replace(self.app.settings.game, **changes)  # validates
        self.app.update_settings(game=game)
        return ", ".join(f"{k} = {v}" for k, v in changes.items()) + ": applies on Reset."

    def _on_switch(self, event: viser.GuiEvent) -> None:
        old = self.app.settings
        local_search = bool(self.local_search.value)
        game = dataclasses.replace(
            old.game, local_search=local_search, restart_at_equilibrium=bool(self.play_on.value)
        )
        # the algorithm's defaults that follow local search (gf-attention's cap, look-ahead: notes 28-29)
        spec = algorithm(old.algo)
        before = spec.game_params(local_search=old.game.local_search)
        game = carry_game(game, before, spec.game_params(local_search=local_search))
        self.app.update_settings(game=game)
        self.message.content = "Applies on Reset."

    def _on_algo(self, event: viser.GuiEvent) -> None:
        label = self.algo.value
        algo = next(a for a in GAME_ALGORITHMS if ALGORITHM_LABELS[a] == label)
        spec, old = algorithm(algo), self.app.settings
        # Table 1's values for the new algorithm (the NOP's LR differs; the attention NOP's fields are its
        # fine-tuning's); they take effect on Reset.
        chp, nop = spec.chp_defaults(), spec.nop_defaults()
        chp = carry_agent(old.chp, chp, algorithm(old.algo).chp_defaults())
        if spec.nop == algorithm(old.algo).nop:
            nop = dataclasses.replace(carry_agent(old.nop, nop), learning_rate=nop.learning_rate)
        ls = old.game.local_search  # the defaults that follow local search (notes 28-29) follow the switch
        game = carry_game(
            old.game, algorithm(old.algo).game_params(local_search=ls), spec.game_params(local_search=ls)
        )
        if game.chp_network not in spec.chp_networks:  # the map CHP is gf-attention's only (Model note 35)
            game = dataclasses.replace(game, chp_network="paper")
        self.app.update_settings(algo=algo, chp=chp, nop=nop, game=game)
        for show in self.on_lr_defaults:
            show(float(nop.learning_rate))
        for show in self.on_algo:
            show()
        self.message.content = (
            f"{label}: applies on Reset (LR_NOP set to Table 1's {format_rate(nop.learning_rate)})."
        )

    def show_settings(self, settings: GameSettings) -> None:
        """Show a game's run settings (a resumed run brings its own)."""
        if settings.algo in GAME_ALGORITHMS:
            self.feedback.set_quietly(self.algo, ALGORITHM_LABELS[settings.algo])
        self.seed.show(int(settings.seed))
        self.nop_epochs.show(int(settings.game.nop_epochs))
        self.rounds.show(int(settings.game.rounds))


def carry_game(game: GameParams, old_defaults: GameParams, new_defaults: GameParams) -> GameParams:
    """``game`` for another algorithm: each field the person left at the old algorithm's default takes the
    new one's (gf-attention's short CHP phases and look-ahead, Model notes 28-29); the person's own values
    stay."""
    changes = {
        f.name: getattr(new_defaults, f.name)
        for f in dataclasses.fields(GameParams)
        if getattr(game, f.name) == getattr(old_defaults, f.name)
    }
    return dataclasses.replace(game, **changes)


def carry_agent(
    old: AgentParams | None, new: AgentParams, old_defaults: AgentParams | None = None
) -> AgentParams:
    """Table 1's ``new`` with the person's own gamma, batch, interval, LR and epsilon from ``old``; with
    ``old_defaults``, a field the person left at the old algorithm's default takes the new one's
    (gf-attention's CHP batch, Model note 28)."""
    if old is None:
        return new
    names = ("learning_rate", "gamma", "batch_size", "target_update_interval", "epsilon_growth")
    own = {
        n: getattr(old, n)
        for n in names
        if old_defaults is None or getattr(old, n) != getattr(old_defaults, n)
    }
    return dataclasses.replace(new, **own)
