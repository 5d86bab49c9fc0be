"""Restore defaults: the Learning tab puts Table 1 back into the running training, the UAV tab the default
UAV (Model note 3); both show the values in force again."""

from __future__ import annotations

from core.model.params import UavParams, chp_defaults, nop_defaults
from tests.helpers import typed, wait_for


def test_learning_defaults_return_to_table_1_in_the_running_game(app):
    game = app.trainer.game
    learning = app.panel.learning
    typed(learning.agents["NOP"].lr, "0.0004")
    typed(learning.agents["CHP"].eps_growth, "1.0002")
    typed(learning.agents["NOP"].gamma, "0.5")
    wait_for(lambda: app.latest.learning_rate_nop == 0.0004 and app.latest.epsilon_growth_chp == 1.0002)
    learning.restore_defaults()
    chp, nop = chp_defaults(True), nop_defaults(True)
    wait_for(lambda: app.latest.learning_rate_nop == nop.learning_rate)
    wait_for(lambda: app.latest.epsilon_growth_chp == chp.epsilon_growth)
    wait_for(lambda: game.nop.params.gamma == nop.gamma)
    assert app.trainer.game is game  # applied in place, no restart
    assert app.settings.nop == nop and app.settings.chp == chp  # Reset keeps them
    assert learning.agents["NOP"].lr.text.value == "0.01"
    assert learning.agents["NOP"].gamma.value == nop.gamma
    assert "Table 1 defaults restored" in learning.message.content


def test_uav_defaults_recompute_the_energies(app):
    wait_for(lambda: "Best energy" in app.panel.status.content)
    uav_tab = app.panel.uav
    typed(uav_tab.fields["mass_kg"], "5.0")
    typed(uav_tab.fields["speed_mps"], "12")
    wait_for(lambda: app.latest.uav.mass_kg == 5.0 and app.latest.uav.speed_mps == 12.0)
    uav_tab.restore_defaults()
    wait_for(lambda: app.latest.uav == UavParams())
    assert app.settings.uav == UavParams()
    assert uav_tab.fields["mass_kg"].text.value == "2"
    assert uav_tab.fields["speed_mps"].value == UavParams().speed_mps
    assert "UAV defaults restored" in uav_tab.message.content
