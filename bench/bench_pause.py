"""Benchmark: how long a click on Pause takes to be shown at 100-200 clusters, and where the time goes.

    python bench/bench_pause.py                          # 100 and 200 clusters, 5 clicks each
    python bench/bench_pause.py --clusters 20 100 200 --repeats 7

For each scale a dashboard trains a generated scenario (K clusters, 10 K sensors on the paper's 7 km x 2 km
area, scenario seed 0; the defaults of run_dashboard.py: the UAV model parked, the training thread at nice
+10) with one 1440 x 900 page open. A real mouse click on Pause (pointer down and up) is timed in the page
until its status says "pausing" or "paused" and the next frame is painted (``bench_dashboard.WATCH_CLICK``),
and split on the server's clock (the same machine's, so the page's timestamps compare):

- click -> received: until the server's event loop has the button's message;
- received -> callback: until viser's thread pool runs the button's callback (``DashboardApp.pause``);
- callback -> queued: until the callback has queued the new status text;
- queued -> shown: until the page shows it (the message waits while the drawing loop is inside
  ``server.atomic()``, is sent, decoded and drawn).

It also prints the longest and the median time the drawing loop spent inside ``server.atomic()`` (nothing is
sent to any page meanwhile) and its longest iteration, over the clicks' stretch. Figures only, no
assertions; the load average is printed beside them (this machine is shared).
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_dashboard import (  # noqa: E402
    CHROMIUM,
    CHROMIUM_ARGS,
    WATCH_CLICK,
    click_scenario,
    print_scale,
    wait,
)

PHASES = ("click -> received", "received -> callback", "callback -> queued", "queued -> shown", "total")
BUSY = "of which the page's main thread was busy (long tasks)"

LONG_TASKS = """() => {
  // Every long task (> 50 ms) of the page's main thread: [start, end] on the machine's clock (ms).
  window.__longTasks = [];
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) {
      const start = performance.timeOrigin + e.startTime;
      window.__longTasks.push([start, start + e.duration]);
    }
  }).observe({ entryTypes: ["longtask"] });
}"""
BUSY_BETWEEN = """([a, b]) => window.__longTasks.reduce(
  (ms, [s, e]) => ms + Math.max(0, Math.min(b, e) - Math.max(a, s)), 0)"""

CLICK_EPOCH_MS = """() => new Promise((resolve) => {
  // The next pointer press's time on the machine's clock (ms since the epoch).
  window.addEventListener("pointerdown", (e) => resolve(performance.timeOrigin + e.timeStamp),
                          { capture: true, once: true });
})"""


class Probe:
    """Server-side timestamps (time.time(), s) of each GUI message received and of the Pause callback."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.received: list[float] = []
        self.callback: list[float] = []
        self.queued: list[float] = []
        self.atomic_s: list[float] = []
        self.iteration_s: list[float] = []

    def mark(self, where: list[float]) -> None:
        with self.lock:
            where.append(time.time())

    def first_after(self, where: list[float], t: float) -> float | None:
        with self.lock:
            return next((x for x in where if x >= t), None)


def install(app, probe: Probe) -> None:
    """Wrap the app's Pause, its server's ``atomic()`` and the GUI message handlers with timestamps."""
    from dashboard import viser_internals

    def wrap(handler):
        if inspect.iscoroutinefunction(handler):

            async def timed(client_id, message):
                probe.mark(probe.received)
                return await handler(client_id, message)

        else:

            def timed(client_id, message):
                probe.mark(probe.received)
                return handler(client_id, message)

        return timed

    viser_internals.wrap_message_handlers(app.server, viser_internals.GuiUpdateMessage, wrap)
    pause = app.pause

    def timed_pause() -> None:
        probe.mark(probe.callback)
        pause()
        probe.mark(probe.queued)

    app.pause = timed_pause
    atomic = app.server.atomic

    @contextlib.contextmanager
    def timed_atomic():
        t = time.perf_counter()
        with atomic():
            yield
        with probe.lock:
            probe.atomic_s.append(time.perf_counter() - t)

    app.server.atomic = timed_atomic


def one_scale(args, browser, clusters: int) -> None:
    from core.model.params import GameParams
    from dashboard.app import DashboardApp, DashboardConfig

    scenario = click_scenario(clusters)
    app = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=scenario,
            game=GameParams(nop_epochs=100_000, rounds=50, chp_max_epochs=args.chp_max_epochs),
            autostart=True,
            training_nice=10,
        )
    )
    probe = Probe()
    install(app, probe)
    page = browser.new_page(viewport={"width": 1440, "height": 900})
    try:
        app.trainer.wait_ready(300)
        page.set_default_timeout(300_000)
        page.goto(app.url)
        page.wait_for_function(
            "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
        )
        page.get_by_role("tab", name="Run", exact=True).wait_for()
        app.baseline.wait(300)
        time.sleep(8.0)  # the first charts, the comparison and the ledger arrive
        load = Path("/proc/loadavg").read_text().split()[:3]
        frames0 = app.frames
        with probe.lock:
            probe.atomic_s.clear()
        page.evaluate(LONG_TASKS)
        rows: dict[str, list[float]] = {name: [] for name in (*PHASES[:4], BUSY, PHASES[4])}
        partners: list[str] = []
        missed = 0
        t_start = time.time()
        for i in range(args.repeats):
            wait(lambda: not app.latest.paused and app.latest.epoch > 0, 60)
            if i == args.repeats // 2:  # the second half while the NOP trains (its route changes often)
                wait(lambda: app.latest.partner == "NOP", 600)
            time.sleep(1.0)
            pause = page.get_by_role("button", name="Pause", exact=True)
            box = pause.bounding_box()
            if box is None or not page.evaluate(WATCH_CLICK, [["paus(ing|ed)"], "State:", ""]):
                missed += 1
                continue
            page.evaluate("() => { window.__click = (" + CLICK_EPOCH_MS + ")(); }")
            page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            (shown_ms,) = page.evaluate("() => window.__watch")
            clicked = page.evaluate("() => window.__click") / 1000.0
            received = probe.first_after(probe.received, clicked - 0.05)
            callback = probe.first_after(probe.callback, clicked - 0.05)
            queued = probe.first_after(probe.queued, clicked - 0.05)
            if shown_ms < 0 or None in (received, callback, queued):
                missed += 1
            else:
                shown = clicked + shown_ms / 1000.0
                marks = (clicked, received, callback, queued, shown)
                for name, a, b in zip(PHASES, marks, marks[1:]):
                    rows[name].append(1000.0 * (b - a))
                rows["total"].append(shown_ms)
                time.sleep(0.3)  # the long task under way at "shown" is reported when it ends
                rows[BUSY].append(page.evaluate(BUSY_BETWEEN, [1000 * queued, 1000 * shown]))
                partners.append(app.latest.partner)
            time.sleep(1.0)
            page.get_by_role("button", name="Resume", exact=True).click()
        seconds = time.time() - t_start
        with probe.lock:
            atomic = list(probe.atomic_s)
        iterations = app.frames - frames0
        print_scale(scenario, load, app.latest.epoch, "Pause clicked until 'pausing' shown", "", rows)
        print(f"\nPartner training at each click: {' '.join(partners)}.")
        if atomic:
            print(
                f"\nDrawing loop: {iterations} iterations in {seconds:.0f} s; inside server.atomic() "
                f"{1000 * statistics.median(atomic):.0f} ms median, {1000 * max(atomic):.0f} ms max "
                f"({len(atomic)} blocks, {100 * sum(atomic) / seconds:.0f} % of the time)."
            )
        print(f"({missed} clicks not timed.)\n")
    finally:
        page.close()
        app.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clusters", type=int, nargs="+", default=[100, 200])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument(
        "--chp-max-epochs",
        type=int,
        default=40,
        help="cap of a CHP phase (the game's default is 400): the NOP phase, whose route changes at every "
        "improvement, comes within minutes",
    )
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(args.torch_threads)
    from playwright.sync_api import sync_playwright

    load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    print(f"# Pause until shown, by scale (load average at start: {load})\n")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            for clusters in args.clusters:
                one_scale(args, browser, clusters)
        finally:
            browser.close()


if __name__ == "__main__":
    main()
