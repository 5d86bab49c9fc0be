"""Shared fixtures: tiny scenarios with a brute-force optimum, and the shared GTSPLIB instances."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from core.model.scenario import Scenario
from tests.helpers import INSTANCES, limbic_scenario

torch.set_num_threads(1)  # small networks: one thread is fastest, and tests run beside other work


@pytest.fixture
def tiny_scenario() -> Scenario:
    """6 clusters of 3 sensors with a base station: small enough for brute force."""
    return limbic_scenario(seed=1)


@pytest.fixture(scope="session")
def instances_dir() -> Path:
    if not INSTANCES.is_dir():
        pytest.skip(f"shared GTSPLIB instances not found at {INSTANCES}")
    return INSTANCES
