"""Shared fixtures: tiny scenarios with a brute-force optimum, and the shared GTSPLIB instances."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import torch

from core.model.params import ScenarioParams
from core.model.scenario import Scenario, generate_scenario

INSTANCES = Path(__file__).resolve().parents[2] / "shared" / "instances"

torch.set_num_threads(1)  # small networks: one thread is fastest, and tests run beside other work


def brute_force_optimum(scenario: Scenario) -> tuple[float, np.ndarray, np.ndarray]:
    """Exact optimum (length, heads, order) by enumerating orders; heads by a layered shortest path.

    For a fixed order the best heads are a shortest path through the clusters' layers, so this is exact.
    Feasible for K <= 8.
    """
    k = scenario.num_clusters
    d = scenario.distance_matrix
    members = scenario.members
    best = (np.inf, None, None)
    first = [] if scenario.has_base else [0]
    rest = [c for c in range(k) if c not in first]
    for perm in itertools.permutations(rest):
        order = list(first) + list(perm)
        starts = [scenario.base_index] if scenario.has_base else list(members[order[0]])
        for start in starts:
            # cost[j] = shortest path from start to member j of the current layer
            if scenario.has_base:
                layer = members[order[0]]
                cost = d[start, layer]
                back = [np.full(len(layer), -1)]
                layers = [layer]
                remaining = order[1:]
            else:
                layer = np.array([start])
                cost = np.zeros(1)
                back = [np.array([-1])]
                layers = [layer]
                remaining = order[1:]
            for c in remaining:
                nxt = members[c]
                total = cost[:, None] + d[np.ix_(layers[-1], nxt)]
                back.append(total.argmin(axis=0))
                cost = total.min(axis=0)
                layers.append(nxt)
            end = scenario.base_index if scenario.has_base else start
            final = cost + d[layers[-1], end]
            j = int(final.argmin())
            if final[j] < best[0] - 1e-9:
                heads_in_order = []
                for li in range(len(layers) - 1, -1, -1):
                    heads_in_order.append(int(layers[li][j]))
                    j = int(back[li][j])
                heads_in_order.reverse()
                heads = np.empty(k, dtype=np.int64)
                heads[order] = heads_in_order
                best = (float(final.min()), heads, np.array(order))
    return best


def limbic_scenario(seed: int = 0, clusters: int = 6, per_cluster: int = 3) -> Scenario:
    """Wide clusters strung along a line: the best sinks sit on the cluster edges facing the route."""
    return generate_scenario(
        ScenarioParams(
            num_sensors=clusters * per_cluster,
            num_clusters=clusters,
            width_m=3000.0,
            depth_m=1000.0,
            cluster_spread_m=250.0,
        ),
        np.random.default_rng(seed),
        name="limbic",
    )


@pytest.fixture
def tiny_scenario() -> Scenario:
    """6 clusters of 3 sensors with a base station: small enough for brute force."""
    return limbic_scenario(seed=1)


@pytest.fixture(scope="session")
def instances_dir() -> Path:
    if not INSTANCES.is_dir():
        pytest.skip(f"shared GTSPLIB instances not found at {INSTANCES}")
    return INSTANCES
