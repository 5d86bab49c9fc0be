"""The game's best route against the central-sink route, priced off the drawing loop, in a thread of its own.

The ledger (``core.routing.ledger``: both routes' sorties, the sensors' energy and lifetime) and the
per-cluster breakdown (``core.game.compare.cluster_breakdown``: each moved sink put back alone, each such
route split into its sorties) are what the headline, the "Limbic vs central" tab, the Side by side figure and
each tab's Per cluster table show. Their cost grows fast with the clusters: at 200 clusters a breakdown
prices about 200 sortie splits, several seconds of Python. Computed in the drawing loop, it held the scene,
the status and every page's "paused" back for as long; and any thread that runs pure Python that long takes
the interpreter lock from the GUI callbacks and the websocket's sends.

So ``ComparisonWorker`` computes them in its own thread ("comparisons"), for the newest best route only, and
after a computation of T seconds rests ``rest_factor`` x T before the next: it never takes more than
1 / (1 + rest_factor) of the interpreter, however often the best route changes. At paper scale T is a few
milliseconds and the comparison follows the route at once; at 200 clusters it lags by its own cost.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass

from core.game.compare import Breakdown, cluster_breakdown
from core.game.events import Snapshot
from core.routing.ledger import Ledger, ledger
from dashboard.baseline import CentralBaseline
from dashboard.figures import RoutePair

REST_FACTOR = 2.0
"""After a computation of T s, the worker waits this many T before the next one."""


def comparison_key(snap: Snapshot, baseline: CentralBaseline) -> tuple:
    """What a comparison depends on: the best route, the central-sink route, the UAV, the height and the
    game's parameters (battery sorties, fleet, radio range, sensor weight)."""
    return (
        snap.best_heads.tobytes(),
        snap.best_order.tobytes(),
        id(baseline),
        snap.uav,
        snap.params,
        snap.scenario.flight_height_m,
        id(snap.scenario),
    )


@dataclass(frozen=True)
class Comparison:
    """Both routes priced for one best route of the game."""

    key: tuple
    """``comparison_key`` of the snapshot and baseline it was computed for."""
    baseline: CentralBaseline
    book: Ledger
    """Both ledgers (``core.routing.ledger``): the headline's and the tab's figures."""
    breakdown: Breakdown
    """Per cluster (``core.game.compare.cluster_breakdown``)."""
    pair: RoutePair
    """The two routes the figures draw."""
    seconds: float
    """How long it took."""


def compare(snap: Snapshot, baseline: CentralBaseline) -> Comparison:
    """Price the snapshot's best route against the central-sink route (what the worker runs)."""
    start = time.perf_counter()
    s = snap.scenario
    game, central = (snap.best_heads, snap.best_order), (baseline.heads, baseline.order)
    book = ledger(s, snap.uav, snap.params, game, central)
    breakdown = cluster_breakdown(
        s, snap.uav, baseline.order, snap.best_heads, snap.best_order, central_heads=baseline.heads
    )
    pair = RoutePair(
        s,
        baseline.order,
        snap.best_heads,
        snap.best_order,
        breakdown.central_energy_j,
        breakdown.game_energy_j,
        uav=snap.uav,
        uavs=snap.params.uavs,
        objective=snap.params.objective,
        central_heads=baseline.heads,
    )
    seconds = time.perf_counter() - start
    return Comparison(comparison_key(snap, baseline), baseline, book, breakdown, pair, seconds)


class ComparisonWorker:
    """Compares the newest (snapshot, baseline) it was given, in the background (see the module).

    Args:
        rest_factor: after a computation of T s, wait ``rest_factor`` x T before the next.
    """

    def __init__(self, rest_factor: float = REST_FACTOR) -> None:
        self.rest_factor = rest_factor
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._wanted: tuple[tuple, Snapshot, CentralBaseline] | None = None
        self._latest: Comparison | None = None
        self.error: str | None = None
        """The last computation's error (reported once on stderr), None after a good one."""
        self._thread = threading.Thread(target=self._run, name="comparisons", daemon=True)
        self._thread.start()

    def latest_for(self, snap: Snapshot | None, baseline: CentralBaseline | None) -> Comparison | None:
        """The newest finished comparison of this scenario and central-sink route (None: none yet), and a
        request for this snapshot's best route if that one is not it (the drawing loop calls this often:
        it costs a key)."""
        if snap is None or baseline is None:
            return None
        key = comparison_key(snap, baseline)
        with self._lock:
            latest = self._latest
            if (latest is None or latest.key != key) and (self._wanted is None or self._wanted[0] != key):
                self._wanted = (key, snap, baseline)
                self._wake.set()
        if latest is None or latest.baseline is not baseline or latest.key[-1] != key[-1]:
            return None  # another area or another central-sink route: nothing to show of it
        return latest

    def wait(self, snap: Snapshot, baseline: CentralBaseline, timeout: float = 60.0) -> Comparison | None:
        """Block until this snapshot's best route is compared (tests and benchmarks)."""
        key = comparison_key(snap, baseline)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            latest = self.latest_for(snap, baseline)
            if latest is not None and latest.key == key:
                return latest
            time.sleep(0.02)
        return None

    def _run(self) -> None:
        rest_until = 0.0
        while not self._stop.is_set():
            self._wake.wait(0.5)
            if self._stop.is_set():
                return
            pause = rest_until - time.monotonic()
            if pause > 0:
                self._stop.wait(pause)
                continue
            with self._lock:
                wanted, self._wanted = self._wanted, None
                self._wake.clear()
                done_already = (
                    self._latest is not None and wanted is not None and self._latest.key == wanted[0]
                )
            if wanted is None or done_already:
                continue
            _, snap, baseline = wanted
            try:
                done = compare(snap, baseline)
            except Exception as e:  # a comparison must never stop the dashboard; say it once
                message = f"{type(e).__name__}: {e}"
                if message != self.error:
                    print(f"dashboard: comparing the routes failed: {message}", file=sys.stderr)
                self.error = message
                continue
            self.error = None
            with self._lock:
                self._latest = done
            rest_until = time.monotonic() + self.rest_factor * done.seconds

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(2.0)


__all__ = ["Comparison", "ComparisonWorker", "compare", "comparison_key"]
