"""The Mission tab's texts over the battery: every cluster out of reach is named (none left as "and N
more"), and each over-battery sortie is marked in its row and counted in the heading."""

from __future__ import annotations

import numpy as np

from core.model.params import UavParams
from core.model.sorties import cluster_reach
from core.results import RouteResult
from dashboard.ledger_texts import reach_markdown, sorties_markdown
from tests.helpers import small_scenario


def test_every_cluster_out_of_reach_is_named_and_over_battery_sorties_are_marked():
    s = small_scenario()
    uav = UavParams(battery_wh=10.0)
    reach = cluster_reach(s, uav)
    text = reach_markdown(reach, s)
    assert len(reach.out_of_reach) > 5 and "more" not in text
    for c in reach.out_of_reach:
        assert f" {int(s.cluster_ids[c])} (" in text
    assert (
        f"at least **{np.ceil(reach.min_battery_wh):.0f} Wh** at 20 % reserve (UAV tab: Battery (Wh))" in text
    )
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    result = RouteResult.from_route(s, uav, "reference", 0, heads, order, s.tour_length(heads, order))
    over = sum(x.energy_j > uav.usable_energy_j for x in result.sorties)
    md = sorties_markdown(result, text)
    assert over > 0 and f", {over} over the battery**" in md
    assert md.count("(over 80 %)** |") == over and md.endswith("\n\n" + text)
    assert f"**{over} of {len(result.sorties)} sorties need more than the usable battery**" in md


def test_a_route_that_fits_says_so_and_has_no_reach_text():
    s = small_scenario()
    assert reach_markdown(cluster_reach(s, UavParams()), s) == ""
    heads, order = s.central_nodes, np.arange(s.num_clusters)
    result = RouteResult.from_route(s, UavParams(), "reference", 0, heads, order, s.tour_length(heads, order))
    md = sorties_markdown(result)
    assert "over" not in md and md.endswith("Every sortie fits the usable battery.")
