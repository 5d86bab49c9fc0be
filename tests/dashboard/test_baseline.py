"""The central-sink baseline: an optimal order through the central nodes, computed off the GUI thread."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.model.params import ScenarioParams
from core.model.scenario import generate_scenario
from dashboard.baseline import BaselineWorker, central_baseline


def scenario(k: int, seed: int = 0):
    return generate_scenario(ScenarioParams(num_sensors=4 * k, num_clusters=k), np.random.default_rng(seed))


def brute_force(s, heads):
    k = len(heads)
    return min(s.tour_length(heads, np.array(p)) for p in itertools.permutations(range(k)))


@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_central_baseline_visits_the_central_nodes_optimally(seed):
    s = scenario(7, seed)
    b = central_baseline(s, time_limit_s=0.2)
    np.testing.assert_array_equal(b.heads, s.central_nodes)
    assert b.tour_length == pytest.approx(s.tour_length(b.heads, b.order))
    assert b.tour_length == pytest.approx(brute_force(s, s.central_nodes), rel=1e-9)
    assert "PyVRP" in b.method


def test_worker_computes_in_the_background_and_keys_by_deployment():
    s = scenario(6)
    worker = BaselineWorker(time_limit_s=0.2)
    worker.request(s)
    assert worker.wait(30)
    first = worker.result(s)
    assert first is not None
    # The same deployment at another height shares the baseline (its length does not depend on h).
    assert worker.result(s.with_height(250.0)) is first
    other = scenario(6, seed=9)
    assert worker.result(other) is None  # never another deployment's result
    worker.request(other)
    assert worker.wait(30)
    assert worker.result(other) is not None and worker.result(s) is None
