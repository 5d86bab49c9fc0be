"""Every run test trains on one torch thread (the runs' results are compared bit for bit, and two pytest
workers share two cores)."""

from __future__ import annotations

import pytest

from tests.helpers import one_torch_thread


@pytest.fixture(autouse=True)
def _one_thread():
    with one_torch_thread():
        yield
