"""The UAV tab's battery fields: applied to the running game (its route is then priced by its sorties)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from core.model.sorties import cluster_reach
from tests.helpers import typed, wait_for


def test_battery_and_reserve_fields_reach_the_game(app):
    uav_tab = app.panel.uav
    typed(uav_tab.fields["battery_wh"], "1")
    typed(uav_tab.fields["reserve_percent"], "10")
    wait_for(lambda: app.latest.uav.battery_wh == 1.0 and app.latest.uav.reserve_percent == 10.0)
    snap = app.latest
    assert float(snap.energy(snap.best_tour_length)) > snap.uav.usable_energy_j  # one battery is not enough
    plan = snap.best_sorties  # so the best route is priced by its sorties (here: not even one sink fits)
    assert snap.best_energy_j == pytest.approx(plan.energy_j) and len(plan.sorties) >= 2
    assert not plan.feasible
    # the Mission tab says which clusters no sortie can reach and the battery that would reach them all
    reach = cluster_reach(snap.scenario, snap.uav)
    wait_for(lambda: "out of reach** from the base" in app.panel.mission.sorties.content)
    text = app.panel.mission.sorties.content
    assert f"**{len(reach.out_of_reach)} cluster(s) out of reach**" in text
    assert (
        f"at least **{np.ceil(reach.min_battery_wh):.0f} Wh** at 10 % reserve (UAV tab: Battery (Wh))" in text
    )
    typed(uav_tab.fields["reserve_percent"], "100")  # refused: the reserve must stay below 100 %
    time.sleep(0.3)
    assert app.settings.uav.reserve_percent == 10.0
    assert "Battery reserve (%) must be a number in [0, 100), got 100" in uav_tab.message.content
