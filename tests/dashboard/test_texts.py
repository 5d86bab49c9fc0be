"""The panel's texts: status block, "Limbic vs central" and formats (pure functions of a snapshot)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from core.game.game import StackelbergGame
from core.model.energy import energy_conserving_percent
from core.model.params import GameParams, ScenarioParams, UavParams
from core.model.scenario import generate_scenario
from dashboard.baseline import central_baseline
from dashboard.texts import (
    PAPER_LEARNING_RATES,
    comparison_markdown,
    format_energy,
    format_rate,
    pending_settled,
    status_markdown,
    training_state,
)


@pytest.fixture(scope="module")
def game():
    s = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    g = StackelbergGame(s, "gf-dueling", seed=0, game=GameParams(nop_epochs=200, rounds=2))
    g.run(max_epochs=120)
    return g


def test_status_names_round_partner_epoch_epsilon_best_energy_equilibrium_and_speed(game):
    snap = game.snapshot()
    text = status_markdown(snap)
    assert f"Epoch: **{snap.epoch}**" in text
    assert f"training: **{snap.partner}**" in text and "Game round: **1**" in text
    assert f"Best energy: **{format_energy(snap.best_energy_j)}**" in text
    assert "Nash equilibrium: **not yet**" in text and "Steps/s:" in text
    eps = snap.epsilon_chp if snap.partner == "CHP" else snap.epsilon_nop
    assert f"ε now: **{eps:.3f}**" in text
    assert "Nash equilibrium: **reached**" in status_markdown(dataclasses.replace(snap, equilibrium=True))


def test_status_shows_the_finish_and_names_the_map_chp(game):
    snap = game.snapshot()
    assert "Finish" not in status_markdown(snap) and "sees the map" not in status_markdown(snap)
    text = status_markdown(dataclasses.replace(snap, finish=(4, 214)))
    assert "Finish: kick **5** of 214" in text
    mapped = dataclasses.replace(snap, params=dataclasses.replace(snap.params, chp_network="map"))
    assert "the CHP that sees the map)" in status_markdown(mapped)


def test_status_shows_errors_and_refused_commands(game):
    snap = dataclasses.replace(
        game.snapshot(), error="RuntimeError: boom", done=True, notice="SetX refused: bad"
    )
    text = status_markdown(snap)
    assert "stopped by an error" in text and "RuntimeError: boom" in text and "SetX refused: bad" in text
    assert training_state(snap) == "error"
    assert "could not be built" in status_markdown(None, build_error="ValueError: algo")


def test_comparison_reports_both_energies_the_saving_and_every_cluster(game):
    snap = game.snapshot()
    base = central_baseline(snap.scenario, time_limit_s=0.2)
    text = comparison_markdown(snap, base)
    central_j = float(snap.energy(base.tour_length))
    assert format_energy(central_j) in text and format_energy(snap.best_energy_j) in text
    saving = energy_conserving_percent(central_j, snap.best_energy_j)
    assert f"**{saving:+.2f} %**" in text
    moved = int((snap.best_heads != snap.scenario.central_nodes).sum())
    assert f"**{moved} of 8** clusters moved" in text
    rows = re.findall(r"^\| C(\d+) \| (\d+) \| (.+) \|$", text, flags=re.MULTILINE)
    assert len(rows) == 8
    for (cid, node, where), head, central in zip(rows, snap.best_heads, snap.scenario.central_nodes):
        assert int(node) == snap.scenario.node_ids[head]
        assert ("off its central node" in where) == (head != central)


def test_comparison_follows_the_uav_and_waits_for_the_baseline(game):
    snap = game.snapshot()
    assert "computing…" in comparison_markdown(snap, None)
    base = central_baseline(snap.scenario, time_limit_s=0.2)
    heavy = dataclasses.replace(snap, uav=UavParams(mass_kg=5.0))
    assert comparison_markdown(heavy, base) != comparison_markdown(snap, base)


def test_learning_rates_of_the_paper_are_written_exactly():
    assert [format_rate(v) for v in PAPER_LEARNING_RATES] == [
        "0.01",
        "0.004",
        "0.002",
        "0.001",
        "0.0004",
        "0.00004",
    ]


@pytest.mark.slow
def test_the_texts_need_no_viser():
    """The panel's texts are pure: importing them loads no GUI library."""
    import subprocess
    import sys

    code = "import sys, dashboard.texts; assert 'viser' not in sys.modules, 'viser imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_status_symbols_render_without_an_emoji_font(game):
    """Debian's Chromium has no emoji font; every symbol is one DejaVu Sans draws (text style)."""
    snap = game.snapshot()
    texts = [
        status_markdown(snap),
        status_markdown(dataclasses.replace(snap, paused=True)),
        status_markdown(dataclasses.replace(snap, paused=True), pending="resume"),
        status_markdown(dataclasses.replace(snap, paused=False, done=False), pending="pause"),
        status_markdown(dataclasses.replace(snap, done=True, error="boom", notice="x")),
        status_markdown(None, build_error="bad"),
    ]
    for text in texts:
        assert "\ufe0f" not in text
        assert not any(
            0x1F000 <= ord(c) <= 0x1FAFF or 0x23E9 <= ord(c) <= 0x23FA or c in "⛔✅" for c in text
        )


def test_a_pause_or_resume_click_shows_at_once_until_the_game_answers(game):
    """The status acknowledges Pause / Resume at once (the game applies them between
    epochs); once the game's snapshot shows the new state, the pending click no longer matters."""
    training = dataclasses.replace(game.snapshot(), paused=False, done=False)
    paused = dataclasses.replace(training, paused=True)
    assert training_state(training, pending="pause") == "pausing"
    assert "❚❚ **pausing**" in status_markdown(training, pending="pause")
    assert training_state(paused, pending="pause") == "paused"
    assert training_state(paused, pending="resume") == "resuming"
    assert "▶ **resuming**" in status_markdown(paused, pending="resume")
    assert training_state(training, pending="resume") == "training"
    finished = dataclasses.replace(training, done=True)
    assert (
        training_state(finished, pending="pause") == training_state(finished, pending="resume") == "finished"
    )
    assert not pending_settled("pause", "training") and pending_settled("pause", "paused")
    assert pending_settled("pause", "finished") and pending_settled("pause", "ready")
    assert not pending_settled("resume", "paused") and not pending_settled("resume", "ready")
    assert pending_settled("resume", "training") and pending_settled(None, "training")


def test_the_legend_names_the_grid_drawn():
    from dashboard.texts import legend_markdown

    assert "grid: 500 m cells, 1 km sections" in legend_markdown(500.0)
    assert "grid: 2.5 km cells, 5 km sections" in legend_markdown(2500.0)
    assert "grid: 10 units cells, 20 units sections" in legend_markdown(10.0, metric=False)
    assert "{grid}" not in legend_markdown(500.0) and "central node" in legend_markdown(500.0)


def test_the_status_says_the_distance_flown_over_all_sorties_and_which_exceed_the_battery(game):
    """The tour is one loop through the sinks; over the battery it is flown as several sorties. The status
    gives their number and the distance flown over all of them (not the tour), and says how many exceed the
    battery."""
    from dashboard.texts import format_length

    snap = game.snapshot()
    fits = dataclasses.replace(snap, uav=UavParams(battery_wh=1e4))  # one sortie: the flight itself
    text = status_markdown(fits)
    flown = snap.scenario.flight_length(snap.best_heads, snap.best_order)
    assert f"(one sortie, {format_length(flown)} flown)" in text
    assert "exceed" not in text
    small = dataclasses.replace(snap, uav=UavParams(battery_wh=30.0))
    plan = small.best_sorties
    n, over = len(plan.sorties), sum(s.energy_j > plan.usable_energy_j for s in plan.sorties)
    assert n > 1 and 0 < over < n
    text = status_markdown(small)
    total = format_length(sum(s.length_m for s in plan.sorties))
    assert f"({n} sorties, {total} flown)" in text
    assert f"⚠ **{over} of {n} sorties exceed the usable battery** (24 of 30 Wh): see the Mission tab" in text


def test_steps_per_second_is_a_dash_while_no_epoch_runs(game):
    """The game measures steps/s while it trains; paused, finished or not started, no epoch runs."""
    training = dataclasses.replace(game.snapshot(), paused=False, done=False, steps_per_s=1234.0)
    assert "Steps/s: **1,234**" in status_markdown(training)
    assert "Steps/s: **1,234**" in status_markdown(training, pending="pause")  # the epoch under way
    for snap, pending, why in (
        (dataclasses.replace(training, paused=True), None, "paused"),
        (dataclasses.replace(training, paused=True), "resume", "paused"),
        (dataclasses.replace(training, paused=True, epoch=0), None, "not started"),
        (dataclasses.replace(training, done=True), None, "finished"),
        (dataclasses.replace(training, done=True, error="boom"), None, "stopped"),
    ):
        text = status_markdown(snap, pending=pending)
        assert f"Steps/s: – ({why})" in text and "1,234" not in text


def test_a_finished_game_says_reset_or_play_on(game):
    text = status_markdown(dataclasses.replace(game.snapshot(), done=True))
    assert "State: ✔ **finished** – Reset or play on" in text
