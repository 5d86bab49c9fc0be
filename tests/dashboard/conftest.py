"""The dashboard tests' shared fixture: a small scenario's app, built without starting the game."""

import pytest

from core.model.params import GameParams
from dashboard.app import DashboardApp, DashboardConfig
from tests.helpers import small_scenario


@pytest.fixture
def app():
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=small_scenario(),
            game=GameParams(nop_epochs=200, rounds=2),
            autostart=False,
            baseline_time_limit_s=0.2,
        )
    )
    assert a.trainer.wait_ready(30)
    yield a
    a.close()
