"""The colours of the CHP's preference (pure): scaled within each cluster on a sequential scale, the
candidates only, the legend's line only while a tab shows them, and the View tab's line per algorithm."""

from __future__ import annotations

import numpy as np

from core.model.scenario import generate_scenario
from dashboard.preference import (
    LEGEND_ENTRY,
    SCALE,
    has_q_values,
    preference_colors,
    preference_note,
    scale_colors,
    within_clusters,
)
from dashboard.tab_view.legend_view import ENTRIES, entries
from tests.helpers import TINY_SCENARIO


def test_scores_are_scaled_within_each_cluster_and_non_candidates_are_left_out():
    cluster = np.array([0, 0, 0, 1, 1, 2, 2])
    scores = np.array([1.0, 3.0, 2.0, -5.0, np.nan, 4.0, 4.0])
    nodes, t = within_clusters(scores, cluster)
    np.testing.assert_array_equal(nodes, [0, 1, 2, 3, 5, 6])
    # cluster 0: low 1, high 3; cluster 1: its one candidate; cluster 2: a tie
    np.testing.assert_allclose(t, [0.0, 1.0, 0.5, 1.0, 1.0, 1.0])


def test_the_scale_runs_from_dark_purple_to_yellow_through_its_stops():
    colors = scale_colors(np.array([0.0, 0.5, 1.0, -1.0, 2.0]))
    assert tuple(colors[0]) == tuple(SCALE[0]) and tuple(colors[2]) == tuple(SCALE[-1])
    assert tuple(colors[1]) == tuple(SCALE[4])
    assert tuple(colors[3]) == tuple(SCALE[0]) and tuple(colors[4]) == tuple(SCALE[-1])  # clipped
    lightness = SCALE @ [0.299, 0.587, 0.114]
    assert np.all(np.diff(lightness) > 0)  # sequential: lighter from low to high


def test_every_candidate_gets_the_colour_of_its_place_in_its_cluster():
    scenario = generate_scenario(TINY_SCENARIO, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    scores = rng.normal(size=scenario.num_sensors)
    scores[::4] = np.nan  # not candidates
    nodes, colors = preference_colors(scenario, scores)
    np.testing.assert_array_equal(nodes, np.flatnonzero(~np.isnan(scores)))
    assert colors.shape == (len(nodes), 3) and colors.dtype == np.uint8
    for members in scenario.members:
        m = [n for n in members if not np.isnan(scores[n])]
        if len(m) < 2:
            continue
        best, worst = max(m, key=lambda n: scores[n]), min(m, key=lambda n: scores[n])
        assert tuple(colors[nodes == best][0]) == tuple(SCALE[-1])
        assert tuple(colors[nodes == worst][0]) == tuple(SCALE[0])


def test_the_legend_lists_the_scale_only_while_the_tab_shows_it():
    assert LEGEND_ENTRY not in entries(False)
    assert entries(False, preference=True) == (*ENTRIES, LEGEND_ENTRY)
    with_both = entries(True, preference=True)
    assert with_both[-1] == LEGEND_ENTRY and len(with_both) == len(ENTRIES) + 2
    assert "low → high" in LEGEND_ENTRY.text and len(LEGEND_ENTRY.colors) == 5


def test_the_view_tab_says_which_chp_has_q_values():
    assert has_q_values("gf-dueling") and has_q_values("gf-dqn") and has_q_values("gf-attention")
    assert not has_q_values("dqn") and not has_q_values("dueling")
    assert "no CHP Q-values" in preference_note("dueling", False)
    assert preference_note("dqn", False).startswith("DQN has no CHP Q-values")
    assert "Dueling Q-network" in preference_note("gf-dueling", True)
    assert "DQN Q-network" in preference_note("gf-dqn", True)
    assert "beside the attention NOP" in preference_note("gf-attention", True)
    assert "waiting" in preference_note("gf-dueling", False)
