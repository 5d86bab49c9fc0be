"""The comparison worker: it prices the newest best route against the central-sink route in its own thread,
as the core prices them, and rests after each computation in proportion to what it cost."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from core.game.compare import cluster_breakdown
from core.routing.ledger import ledger
from dashboard.comparisons import ComparisonWorker, compare, comparison_key


def snapshot_and_baseline(app):
    app.baseline.wait(60)
    snap = app.latest
    return snap, app.baseline.result(snap.scenario, snap.params.radio_range_m)


def test_a_comparison_is_the_cores_ledger_and_breakdown(app):
    snap, base = snapshot_and_baseline(app)
    done = compare(snap, base)
    book = ledger(
        snap.scenario, snap.uav, snap.params, (snap.best_heads, snap.best_order), (base.heads, base.order)
    )
    assert done.book == book
    assert done.breakdown == cluster_breakdown(
        snap.scenario, snap.uav, base.order, snap.best_heads, snap.best_order
    )
    assert np.array_equal(done.pair.heads, snap.best_heads) and done.pair.uav == snap.uav
    assert done.key == comparison_key(snap, base) and done.seconds > 0


def test_the_worker_prices_the_newest_route_and_rests_after_each(app, monkeypatch):
    snap, base = snapshot_and_baseline(app)
    worker = ComparisonWorker(rest_factor=3.0)
    calls: list[float] = []
    gate = threading.Event()

    def slow_compare(s, b):
        if threading.current_thread() is not worker._thread:  # the app's own worker
            return compare(s, b)
        calls.append(time.monotonic())
        gate.wait(5)
        done = compare(s, b)
        return dataclasses.replace(done, seconds=0.2)  # as if it had taken 0.2 s

    monkeypatch.setattr("dashboard.comparisons.compare", slow_compare)
    try:
        assert worker.latest_for(snap, base) is None  # asked for, not done yet
        time.sleep(0.1)
        other = dataclasses.replace(snap, best_order=snap.best_order[::-1].copy())
        worker.latest_for(other, base)  # a newer best route while the first is priced: it replaces the wish
        worker.latest_for(snap, base)
        gate.set()
        first = worker.wait(snap, base, 10)
        assert first is not None and first.key == comparison_key(snap, base)
        worker.latest_for(other, base)
        second = worker.wait(other, base, 10)
        assert second is not None
        assert len(calls) == 2, "the wish made while the first was priced was the newest one, priced once"
        assert calls[1] - calls[0] >= 3.0 * 0.2 - 0.05, "it rests rest_factor x the last computation's time"
        # another central-sink route: nothing of the old one is shown
        assert worker.latest_for(snap, dataclasses.replace(base)) is None
    finally:
        worker.close()
