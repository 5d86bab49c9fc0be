"""The radio range's texts: a refusal names the smallest range that works, a new range asks before it
discards a played game, and the line after it says what the new game does."""

from __future__ import annotations

import math
from types import SimpleNamespace

from core.model.radio import sink_candidates
from dashboard.ledger_texts import (
    radio_range_applied,
    radio_range_named,
    radio_range_question,
    radio_range_refusal,
)
from tests.helpers import small_scenario


def test_a_refused_range_names_the_smallest_range_that_gives_every_cluster_a_candidate():
    scenario = small_scenario()
    need = sink_candidates(scenario, None).reach_m
    smallest = max(math.ceil(need[m].min()) for m in scenario.members)
    text = radio_range_refusal(sink_candidates(scenario, 10.0), scenario)
    assert text.startswith(
        f"Radio range 10 m leaves {scenario.num_clusters} cluster(s) without a sink candidate"
    )
    assert text.endswith(f"the smallest range that gives every cluster a candidate is {smallest} m")
    assert not sink_candidates(scenario, float(smallest)).uncovered  # and that range does work
    assert sink_candidates(scenario, float(smallest) - 1.0).uncovered


def test_a_new_range_asks_only_when_it_discards_a_played_game():
    what = radio_range_named(500.0)
    assert what == "Radio range 500 m" and radio_range_named(None) == "No radio range"
    ready = SimpleNamespace(done=False, epoch=0, best_energy_j=1.0e6)
    assert radio_range_question(None, what) is None and radio_range_question(ready, what) is None
    finished = SimpleNamespace(done=True, epoch=400, best_energy_j=1_132_900.0)
    assert radio_range_question(finished, what).startswith(
        "Radio range 500 m starts a new game and discards the finished result (best 1,132.9 kJ): press Enter"
    )
    running = SimpleNamespace(done=False, epoch=52, best_energy_j=1_132_900.0)
    assert "discards the game in progress (epoch 52, best 1,132.9 kJ)" in radio_range_question(running, what)
    assert radio_range_applied(what, 37, 40, training=False).endswith("a new game is ready: press Start.")
    assert radio_range_applied(what, 37, 40, training=True).endswith("a new game started and trains.")
