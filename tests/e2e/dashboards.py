"""The small dashboard and page that several browser tests share (8 clusters, 40 sensors, not started)."""

from __future__ import annotations

import contextlib

import numpy as np

from core.model.params import GameParams, ScenarioParams
from core.model.scenario import generate_scenario
from dashboard.app import DashboardApp, DashboardConfig


@contextlib.contextmanager
def small_dashboard(**changes):
    """A dashboard on a generated 8-cluster scenario, waiting for Start, pages opening with the UAV model
    hidden (no pose updates, so the browser redraws only for changes); ``changes``: other config fields."""
    scenario = generate_scenario(ScenarioParams(num_sensors=40, num_clusters=8), np.random.default_rng(0))
    a = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=scenario,
            game=GameParams(nop_epochs=400, rounds=2),
            autostart=False,
            baseline_time_limit_s=0.5,
            **{"uav_hz": 4.0, "show_uav": False, **changes},
        )
    )
    try:
        assert a.trainer.wait_ready(60)
        yield a
    finally:
        a.close()


@contextlib.contextmanager
def dashboard_page(browser, url: str):
    """A 1440 x 900 page on ``url``, loaded up to its control tabs; closed on exit."""
    p = browser.new_page(viewport={"width": 1440, "height": 900})
    p.set_default_timeout(30_000)
    try:
        p.goto(url)
        p.get_by_role("tab", name="UAV").wait_for()
        yield p
    finally:
        p.close()
