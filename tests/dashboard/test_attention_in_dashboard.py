"""G-F Attention in the dashboard: its NOP's fields mean what they say, or are visibly disabled."""

from __future__ import annotations

from core.algorithms import algorithm
from core.model.params import GameParams, attention_nop_defaults, chp_defaults
from dashboard.panel.run_tab import carry_game
from tests.helpers import typed, wait_for


def test_carry_game_takes_the_new_defaults_and_keeps_the_persons_values():
    dueling, attention = algorithm("gf-dueling").game_params(), algorithm("gf-attention").game_params()
    mine = GameParams(nop_epochs=800, chp_patience=60, chp_max_epochs=400)
    moved = carry_game(mine, dueling, attention)
    assert (moved.nop_epochs, moved.chp_patience, moved.chp_max_epochs) == (800, 20, 50)
    assert carry_game(moved, attention, dueling) == mine  # and back
    own = GameParams(chp_patience=33)
    assert carry_game(own, dueling, attention).chp_patience == 33


def test_switching_to_gf_attention_trains_its_nop_with_the_typed_rate(app):
    learning = app.panel.learning.agents["NOP"]
    assert not learning.gamma.text.disabled
    app.panel.run.algo.value = "G-F Attention"
    wait_for(lambda: app.settings.algo == "gf-attention")
    # The NOP's fields are the attention NOP's: its LR shown, the DQN-only ones disabled and explained.
    assert app.settings.nop == attention_nop_defaults()
    assert learning.lr.value == attention_nop_defaults().learning_rate
    assert learning.gamma.text.disabled and learning.batch.text.disabled
    assert learning.target_interval.text.disabled
    assert learning.note is not None and learning.note.visible
    assert not app.panel.learning.agents["CHP"].gamma.text.disabled
    assert app.settings.game.chp_max_epochs == 50  # Model note 28: with local search
    assert app.settings.chp.batch_size == 128  # and its CHP batch
    assert app.settings.game.reply_lookahead == 0  # Model note 29: the local search looks ahead itself
    app.panel.run.local_search.value = False  # the learners alone: longer phases, the NOP's-reply look-ahead
    game = app.settings.game
    assert (game.chp_max_epochs, game.reply_lookahead, game.local_search) == (100, 4, False)
    app.panel.run.local_search.value = True
    game = app.settings.game
    assert (game.chp_max_epochs, game.reply_lookahead, game.local_search) == (50, 0, True)
    # switching algorithm with local search off gives the learners-alone look-ahead
    app.panel.run.local_search.value = False
    app.panel.run.algo.value = "G-F Dueling"
    wait_for(lambda: app.settings.game.chp_max_epochs == 400)
    assert app.settings.game.reply_lookahead == 0
    app.panel.run.algo.value = "G-F Attention"
    wait_for(lambda: app.settings.algo == "gf-attention")
    assert app.settings.game.chp_max_epochs == 100 and app.settings.game.reply_lookahead == 4
    app.panel.run.local_search.value = True
    assert app.settings.game.chp_max_epochs == 50 and app.settings.game.reply_lookahead == 0
    old = app.trainer.game
    app.panel.run.reset.value = True
    wait_for(lambda: app.trainer.game is not old)
    game = app.trainer.game
    assert game.algo == "gf-attention" and game.params.chp_patience == 20
    # A typed LR drives the fine-tuning's Adam step in the running game.
    typed(learning.lr, "0.0005")
    wait_for(lambda: game.nop.optimizer.param_groups[0]["lr"] == 0.0005)
    # A DQN-only value is refused by name, nothing changes.
    typed(learning.gamma, "0.5")
    assert "does not apply to the attention NOP" in app.panel.learning.message.content
    assert app.settings.nop.gamma == attention_nop_defaults().gamma
    app.panel.learning.restore_defaults()
    assert "a CHP batch of 128" in app.panel.learning.message.content
    assert app.settings.chp.batch_size == 128
    assert app.panel.learning.agents["CHP"].batch.value == 128
    wait_for(lambda: game.nop.optimizer.param_groups[0]["lr"] == attention_nop_defaults().learning_rate)
    assert game.error is None
    app.start()
    wait_for(lambda: app.latest.epoch >= 3, timeout=60)
    assert not app.latest.error
    # Back to G-F Dueling: its fields are live again, Table 1's LR shown.
    app.panel.run.algo.value = "G-F Dueling"
    wait_for(lambda: app.settings.algo == "gf-dueling")
    assert not learning.gamma.text.disabled and not learning.note.visible
    assert app.settings.game.chp_max_epochs == 400
    assert app.settings.chp == chp_defaults(True)  # Table 1's batch again
