"""The Limbic vs central tab's radio range and sensor weight, the two ledgers, and the sorties shown."""

from __future__ import annotations

import time

import numpy as np

from core.model.radio import sink_candidates
from core.routing.ledger import ledger
from dashboard.scene import sortie_over_battery
from dashboard.texts import format_energy
from tests.helpers import typed, wait_for


def test_radio_range_starts_a_new_game_held_to_the_range(app):
    results = app.panel.results
    scenario = app.settings.scenario
    need = sink_candidates(scenario, None).reach_m
    # The least range every cluster can meet, plus 1 %: some nodes are then out of the candidates.
    r = round(1.01 * max(float(need[m].min()) for m in scenario.members), 1)
    mask = sink_candidates(scenario, r).mask
    assert not mask.all()
    before = app.trainer.game
    typed(results.radio_range, str(r))
    wait_for(lambda: app.latest is not None and app.latest.params.radio_range_m == r)
    assert app.trainer.game is not before  # a range changes the action space: a new game
    assert "a new game is ready: press Start" in results.trade_off.message.content  # it had not started
    app.start()
    wait_for(lambda: app.latest.epoch >= 30, timeout=60)
    snap = app.latest
    # Independently of the masks: every member lies within range of its cluster's chosen sink.
    for c, members in enumerate(scenario.members):
        d = np.linalg.norm(scenario.positions[members] - scenario.positions[snap.best_heads[c]], axis=1)
        assert d.max() <= r
        d = np.linalg.norm(scenario.positions[members] - scenario.positions[snap.heads[c]], axis=1)
        assert d.max() <= r
    base = wait_for(lambda: app.baseline.result(scenario, r), timeout=30)
    assert mask[base.heads].all()  # the central nodes keep to the range too
    text = wait_for(lambda: f"radio range {r:g} m" in results.ledger.content and results.ledger.content)
    assert "Lifetime (collection rounds)" in text and "Sensors per collection round" in text


def test_a_bad_radio_range_is_refused_and_changes_nothing(app):
    results = app.panel.results
    game = app.trainer.game
    for text, says in (("abc", "must be a number"), ("-5", "> 0"), ("10", "needs")):
        typed(results.radio_range, text)
        time.sleep(0.2)
        message = results.trade_off.message.content
        assert "Radio range" in message and says in message and "radio_range_m" not in message, message
        assert app.settings.game.radio_range_m is None and app.trainer.game is game
        assert results.radio_range.text.value == "0"  # the value in force is shown again


def test_sensor_weight_applies_to_the_running_game(app):
    results = app.panel.results
    game = app.trainer.game
    typed(results.sensor_weight, "2.5")
    wait_for(lambda: app.latest.params.sensor_weight == 2.5)
    assert app.trainer.game is game and app.settings.game.sensor_weight == 2.5
    typed(results.sensor_weight, "-1")
    time.sleep(0.2)
    assert "Sensor weight W must be" in results.trade_off.message.content
    assert app.settings.game.sensor_weight == 2.5


def test_the_ledger_shows_core_ledger_numbers(app):
    results = app.panel.results
    snap = app.latest
    base = wait_for(lambda: app.baseline.result(snap.scenario), timeout=30)
    book = ledger(
        snap.scenario, snap.uav, snap.params, (snap.best_heads, snap.best_order), (base.heads, base.order)
    )
    text = wait_for(lambda: "Both ledgers** (" in results.ledger.content and results.ledger.content)
    assert format_energy(book.game.sensor_j) in text and format_energy(book.central.sensor_j) in text
    assert f"**{book.lifetime_change_rounds:+,}**" in text
    life = book.lifetime_change_rounds
    said = f"{abs(life):,} rounds {'longer' if life > 0 else 'less'}" if life else "as long"
    assert f"the network lives {said}" in text
    assert format_energy(book.game.uav_j) in text and format_energy(book.central.uav_j) in text


def test_sorties_are_listed_and_drawn_each_in_its_colour(app):
    typed(app.panel.uav.fields["battery_wh"], "40")  # the small scenario's route then needs several
    wait_for(lambda: app.latest.uav.battery_wh == 40.0)
    snap = app.latest
    n = len(snap.best_sorties.sorties)
    assert n >= 2
    text = wait_for(
        lambda: f"{n} sorties" in app.panel.mission.sorties.content and app.panel.mission.sorties.content
    )
    assert "| 1 | blue |" in text and "| 2 | orange |" in text

    def drawn_colours() -> int:
        return len(np.unique(app.scene.route_segments[1].reshape(-1, 3), axis=0))

    # Each sortie within the battery in its own colour; those over it in red and yellow dashes.
    over = sortie_over_battery(snap.best_sorties)
    wait_for(lambda: drawn_colours() >= over.count(False) + (2 if any(over) else 0))
