"""Benchmark the dashboard: training speed with a browser attached, GUI-to-training latency, memory over time.

    python bench/bench_dashboard.py                    # paper scenario, 600 epochs, 3 minutes of memory
    samples, then the clicks at 20 and 100 clusters
    python bench/bench_dashboard.py --minutes 10 --epochs 1000
    python bench/bench_dashboard.py --no-browser       # the server's own overhead, no Chromium
    python bench/bench_dashboard.py --part clicks --clusters 20 100 --repeats 7   # section 2b alone

Three figures, printed (no assertions; the pass/fail checks live in tests/):

1. Training speed: the same game (scenario, algorithm, seed, budget) runs ``--epochs`` epochs headless
   (``StackelbergGame.run``) and inside the dashboard with one headless Chromium connected; the game's own
   clock (history ``wall_s``) at that epoch gives the steps/s of each and their ratio. The work is identical
   (same seed), so the ratio is the dashboard's cost. Chromium's and the server's CPU use are shown beside.
2. Latency: a click on Pause (and Resume) in the browser, and an LR_NOP change, until the training thread
   has applied it (the game published a snapshot with the new state), and until training actually stopped;
   2b. in a 1440 x 900 page, training running, at each scale of ``--clusters``: a real mouse click (pointer
   down and up) on Pause until the page's status says "paused" (Resume: "training"), and on each tab of the
   control panel until that tab is selected and shows a text of its own; timed in the page from the
   pointer-down event's timestamp until the text is visible and the next frame painted.
3. Memory: the server process's resident set size sampled every 10 s for ``--minutes`` of training with the
   browser connected (a finished game is restarted), with its slope after a one-minute warm-up.

The browser is Debian's /usr/bin/chromium driven by Playwright; it renders WebGL in software when the
machine has no GPU, which costs CPU that the training thread then lacks (reported, not hidden).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import threading
import time
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


WATCH_CLICK = """([patterns, scope, tab]) => {
  // Arm a watch for the next pointer press anywhere in the page: window.__watch resolves with, for each of
  // ``patterns``, the ms from that press (its event timestamp: when the input reached the page) until a
  // visible text node matches it (inside the element whose text starts with ``scope``, if given), with
  // ``tab`` (if given) selected, and the next frame painted; -1 if not within 10 s. Returns false if the
  // first pattern is shown already.
  const res = patterns.map((p) => new RegExp(p));
  const visible = (e) => e && e.isConnected && e.getClientRects().length > 0;
  const shown = (re) => {
    if (tab) {
      const t = [...document.querySelectorAll('[role="tab"]')].find((e) => e.innerText.trim() === tab);
      if (!t || t.getAttribute("aria-selected") !== "true") return false;
    }
    if (scope) {
      const p = [...document.querySelectorAll("p")].find((e) => e.textContent.startsWith(scope));
      return !!p && re.test(p.textContent) && visible(p);
    }
    const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
    for (let n = walk.nextNode(); n; n = walk.nextNode()) {
      if (re.test(n.textContent.trim()) && visible(n.parentElement)) return true;
    }
    return false;
  };
  if (shown(res[0])) return false;
  window.__watch = new Promise((resolve) => {
    let t0 = null;
    const seen = res.map(() => false);
    const times = res.map(() => -1);
    const observer = new MutationObserver(() => check());
    const finish = () => { observer.disconnect(); clearTimeout(timer); resolve(times); };
    const timer = setTimeout(finish, 10000);
    const check = () => {
      if (t0 === null) return;
      res.forEach((re, i) => {
        if (seen[i] || !shown(re)) return;
        seen[i] = true;
        // rAF runs just before the next paint; a message posted from it arrives after that paint.
        requestAnimationFrame(() => {
          const channel = new MessageChannel();
          channel.port1.onmessage = () => {
            times[i] = performance.now() - t0;
            if (times.every((t) => t >= 0)) finish();
          };
          channel.port2.postMessage(0);
        });
      });
    };
    window.addEventListener("pointerdown", (e) => { t0 = e.timeStamp; check(); },
                            { capture: true, once: true });
    const what = { subtree: true, childList: true, characterData: true, attributes: true };
    observer.observe(document.body, what);
  });
  return true;
}"""
"""Arm a click-to-shown watch in the page (then click with the real mouse and await ``window.__watch``)."""

CONTROL_TABS = {
    "Run": "^Start$",
    "Learning": "^CHP \\(cluster heads\\)$",
    "UAV": "^Mass m \\(kg\\)$",
    "Scenario": "^Clusters K$",
    "Mission": "^Export format$",
    "Runs": "^Resume selected$",
    "View": "^Route drawn \\(this tab\\)$",
}
"""The control panel's tabs and a text each shows first (a label, button or folder of its own)."""


def click_until_shown(
    page, locator, patterns: list[str], scope: str = "", tab: str = ""
) -> list[float | None]:
    """A real mouse click on ``locator`` (pointer down and up, as a person clicks) and, for each pattern, the
    ms until the page shows it (see ``WATCH_CLICK``); None where it never was within 10 s (all None if the
    first was shown before the click)."""
    box = locator.bounding_box()
    if box is None or not page.evaluate(WATCH_CLICK, [patterns, scope, tab]):
        return [None] * len(patterns)
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    return [None if ms < 0 else float(ms) for ms in page.evaluate("() => window.__watch")]


def rss_mb(pid: int | None = None) -> float:
    """Resident set size (MB) of a process (default: this one, the server)."""
    for line in Path(f"/proc/{pid or 'self'}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def cpu_seconds(pids: list[int]) -> float:
    total = 0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])
        except (OSError, IndexError):
            pass
    return total / os.sysconf("SC_CLK_TCK")


def chromium_pids() -> list[int]:
    out = subprocess.run(["pgrep", "-f", "chromium"], capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


class Recorder:
    """A second listener on the game: (perf_counter, epoch, paused, lr_nop) of every snapshot."""

    def __init__(self) -> None:
        self.events: list[tuple[float, int, bool, float]] = []
        self.lock = threading.Lock()

    def __call__(self, snap) -> None:
        with self.lock:
            self.events.append((time.perf_counter(), snap.epoch, snap.paused, snap.learning_rate_nop))

    def since(self, t0: float) -> list[tuple[float, int, bool, float]]:
        with self.lock:
            return [e for e in self.events if e[0] >= t0]


def wait(predicate, timeout: float, interval: float = 0.002):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    return None


def click_scenario(clusters: int):
    """The paper's scenario (seed 0) for 20 clusters; otherwise what the Scenario tab's New scenario builds
    with K clusters and 10 sensors each on the paper's 7 km x 2 km area (scenario seed 0)."""
    import numpy as np

    from core.model.params import ScenarioParams
    from core.model.scenario import generate_scenario, paper_scenario

    if clusters == 20:
        return paper_scenario(0)
    params = ScenarioParams(num_clusters=clusters, num_sensors=10 * clusters)
    return generate_scenario(params, np.random.default_rng(0), name=f"generated-{clusters}x{10 * clusters}")


def print_scale(scenario, load: list[str], epoch: int, what: str, note: str, rows: dict) -> None:
    """One scale's heading (the scenario, the load average before and now, the epoch reached) and its
    table: for each row of ``rows`` ({name: ms samples}), the median, the max and every sample."""
    now = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    print(
        f"### {scenario.name}: {scenario.num_clusters} clusters, {scenario.num_sensors} sensors "
        f"(load average before: {' '.join(load)}, after: {now}; epoch {epoch})\n"
    )
    print(f"| {what} | median | max | samples, in order (ms{'; ' + note if note else ''}) |")
    print("|---|---:|---:|---|")
    for name, values in rows.items():
        if values:
            each = " ".join(f"{v:.0f}" for v in values)
            print(f"| {name} | {statistics.median(values):.0f} | {max(values):.0f} | {each} |")


def part_clicks(args, browser) -> None:
    """2b. Click in the page -> shown on the page, for each scale in ``--clusters``, training running."""
    from core.model.params import GameParams
    from dashboard.app import DashboardApp, DashboardConfig

    print("## 2b. Click in the page -> shown on the page (ms; real mouse click until the text is shown and")
    print("the next frame painted; training running)\n")
    for clusters in args.clusters:
        scenario = click_scenario(clusters)
        app = DashboardApp(
            DashboardConfig(
                port=0,
                scenario=scenario,
                algo=args.algo,
                seed=args.seed,
                game=GameParams(nop_epochs=100_000, rounds=50),
                autostart=True,
                scene_hz=args.fps,
                uav_hz=args.fps,
                show_uav=not args.no_uav,
                fly_uav=args.fly_uav,
                training_nice=args.training_nice,
            )
        )
        page = browser.new_page(viewport={"width": 1440, "height": 900})
        try:
            app.trainer.wait_ready(120)
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']",
                timeout=120_000,
            )
            page.get_by_role("tab", name="Run", exact=True).wait_for(timeout=60_000)
            time.sleep(5.0)  # the first charts and the comparison arrive
            load = Path("/proc/loadavg").read_text().split()[:3]
            shown: dict[str, list[float]] = {
                "Pause -> 'pausing' or 'paused' in the status": [],
                "Pause -> 'paused' (the game applied it)": [],
                "Resume -> 'resuming' or 'training'": [],
            }
            shown.update({f"tab switch to {tab}": [] for tab in CONTROL_TABS})
            missed: list[str] = []

            def tab(name: str):
                return page.get_by_role("tab", name=name, exact=True).first

            def keep(names: list[str], values: list[float | None]) -> None:
                for name, ms in zip(names, values):
                    (shown[name].append(ms) if ms is not None else missed.append(name.split(" ->")[0]))

            for _ in range(args.repeats):
                for name, pattern in [*list(CONTROL_TABS.items())[1:], ("Run", CONTROL_TABS["Run"])]:
                    time.sleep(0.4)
                    keep([f"tab switch to {name}"], click_until_shown(page, tab(name), [pattern], tab=name))
                wait(lambda: not app.latest.paused and app.latest.epoch > 0, 30)
                time.sleep(0.5)
                pause = page.get_by_role("button", name="Pause", exact=True)
                ms = click_until_shown(page, pause, ["paus(ing|ed)", "paused"], scope="State:")
                keep(list(shown)[:2], ms)
                time.sleep(0.5)
                resume = page.get_by_role("button", name="Resume", exact=True)
                keep([list(shown)[2]], click_until_shown(page, resume, ["resuming|training"], scope="State:"))
            print_scale(scenario, load, app.latest.epoch, "click", "a tab's first is its first visit", shown)
            print(f"\n({len(missed)} clicks not timed{': ' + ', '.join(missed) if missed else ''}.)\n")
        finally:
            page.close()
            app.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=600, help="epochs of the speed comparison")
    parser.add_argument("--minutes", type=float, default=3.0, help="length of the memory run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algo", default="gf-dueling")
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=max(1, (os.cpu_count() or 2) - 1),
        help="torch threads for both runs (run_dashboard.py's default: cores - 1)",
    )
    parser.add_argument("--repeats", type=int, default=5, help="latency samples of each kind")
    parser.add_argument("--no-browser", action="store_true", help="measure the server alone")
    parser.add_argument(
        "--part",
        choices=("all", "server", "clicks"),
        default="all",
        help="server: sections 1, 2 and 3 (paper scale); clicks: section 2b (click to shown, per scale)",
    )
    parser.add_argument(
        "--clusters",
        type=int,
        nargs="+",
        default=[20, 100],
        help="scales of section 2b (20: the paper's scenario; K: a generated 7 km x 2 km one, 10 K sensors)",
    )
    parser.add_argument(
        "--fps",
        type=float,
        default=10.0,
        help="the dashboard's scene rate (run_dashboard.py --fps); each frame makes the browser redraw",
    )
    parser.add_argument(
        "--no-uav",
        action="store_true",
        help="pages open with the UAV model hidden (run_dashboard.py --no-uav)",
    )
    parser.add_argument(
        "--training-nice",
        type=int,
        default=10,
        help="the training thread's nice increment (run_dashboard.py --training-nice)",
    )
    parser.add_argument(
        "--fly-uav",
        action="store_true",
        help="pages open with the UAV model flying (run_dashboard.py --fly-uav): each pose update redraws",
    )
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(args.torch_threads)
    from core.game.game import StackelbergGame
    from core.model.params import GameParams
    from core.model.scenario import paper_scenario
    from dashboard.app import DashboardApp, DashboardConfig

    scenario = paper_scenario(0)
    game_params = GameParams(nop_epochs=4000, rounds=5)
    n = args.epochs
    use_browser = not args.no_browser and CHROMIUM.exists()
    print(
        f"# Dashboard benchmark: {scenario.name}, {args.algo}, seed {args.seed}, torch threads "
        f"{args.torch_threads}, {os.cpu_count()} CPUs, browser: {'chromium' if use_browser else 'none'}, "
        f"scene {args.fps:g} fps, UAV model "
        + ("hidden" if args.no_uav else "flying" if args.fly_uav else "waiting at the route's start")
        + f", training nice +{args.training_nice}"
    )
    print(f"load average at start: {Path('/proc/loadavg').read_text().split()[:3]}\n")
    if args.part == "clicks" and use_browser:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            part_clicks(args, browser)
            browser.close()
        return

    # ------------------------------------------------------------------ 1. speed
    headless = StackelbergGame(scenario, args.algo, args.seed, game=game_params)
    headless.run(max_epochs=n)
    head_wall = float(headless.history.view().column("wall_s")[n - 1])
    steps = headless.env_steps

    app = DashboardApp(
        DashboardConfig(
            port=0,
            scenario=scenario,
            algo=args.algo,
            seed=args.seed,
            game=game_params,
            autostart=False,
            scene_hz=args.fps,
            uav_hz=args.fps,
            show_uav=not args.no_uav,
            fly_uav=args.fly_uav,
            training_nice=args.training_nice,
        )
    )
    playwright = browser = page = None
    try:
        app.trainer.wait_ready(60)
        app.baseline.wait(60)
        if use_browser:
            from playwright.sync_api import sync_playwright

            playwright = sync_playwright().start()
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']",
                timeout=120_000,
            )
            time.sleep(3.0)
        pids = chromium_pids() if use_browser else []
        c0, s0, t0 = cpu_seconds(pids), cpu_seconds([os.getpid()]), time.perf_counter()
        app.start()
        wait(lambda: app.latest.epoch >= n, timeout=3600, interval=0.05)
        c1, s1, t1 = cpu_seconds(pids), cpu_seconds([os.getpid()]), time.perf_counter()
        dash_wall = float(app.latest.history.column("wall_s")[n - 1])
        print("## 1. Training speed (same scenario, seed and epochs)\n")
        print("| run | wall s for the epochs | env steps/s |")
        print("|---|---:|---:|")
        print(f"| headless `StackelbergGame.run` | {head_wall:.2f} | {steps / head_wall:,.0f} |")
        print(
            f"| dashboard + {'1 browser' if use_browser else 'no browser'} | {dash_wall:.2f} | "
            f"{steps / dash_wall:,.0f} |"
        )
        print(
            f"\nratio: **{100 * head_wall / dash_wall:.0f} %** of the headless speed ({n} epochs, "
            f"{steps} env "
            f"steps). During the dashboard run: server process {100 * (s1 - s0) / (t1 - t0):.0f} % CPU"
            + (f", Chromium {100 * (c1 - c0) / (t1 - t0):.0f} % CPU" if use_browser else "")
            + ".\n"
        )

        # ------------------------------------------------------------------ 2. latency
        recorder = Recorder()
        app.trainer.game.subscribe(recorder)
        posted: list[float] = []  # when a GUI callback handed its command to the training thread
        trainer_post = app.trainer.post

        def timed_post(command) -> None:
            posted.append(time.perf_counter())
            trainer_post(command)

        app.trainer.post = timed_post  # type: ignore[method-assign]
        callback_to_applied: list[float] = []
        click_to_callback: list[float] = []

        def split(t_click: float, t_applied: float) -> None:
            after = [p for p in posted if p >= t_click]
            if after:
                click_to_callback.append(1000 * (after[0] - t_click))
                callback_to_applied.append(1000 * (t_applied - after[0]))

        pause_applied, pause_stopped, resume_applied, lr_applied = [], [], [], []
        print("## 2. GUI change -> training (ms)\n")
        for i in range(args.repeats):
            wait(lambda: not app.latest.paused, 10)
            if page is not None:
                page.get_by_role("tab", name="Run", exact=True).click()
                pause_button = page.get_by_role("button", name="Pause").element_handle()
                resume_button = page.get_by_role("button", name="Resume").element_handle()
            time.sleep(0.5)
            t = time.perf_counter()
            if page is not None:  # a DOM click (no Playwright actionability waits, which take frames)
                pause_button.evaluate("button => button.click()")
            else:
                app.panel.run.pause.value = True
            wait(lambda: any(e[2] for e in recorder.since(t)), 10)
            paused_at = next(e[0] for e in recorder.since(t) if e[2])
            time.sleep(1.0)
            events = recorder.since(t)
            last_epoch = max(e[1] for e in events)
            stopped_at = min(e[0] for e in events if e[1] == last_epoch)
            pause_applied.append(1000 * (paused_at - t))
            split(t, paused_at)
            pause_stopped.append(1000 * (max(stopped_at, paused_at) - t))
            t = time.perf_counter()
            if page is not None:
                resume_button.evaluate("button => button.click()")
            else:
                app.panel.run.resume.value = True
            wait(lambda: any(e[1] > last_epoch for e in recorder.since(t)), 10)
            resumed_at = next(e[0] for e in recorder.since(t) if not e[2])
            resume_applied.append(1000 * (resumed_at - t))
            split(t, resumed_at)
            value = (0.002, 0.004)[i % 2]
            if page is not None:
                page.get_by_role("tab", name="Learning").click()
                time.sleep(0.3)
            t = time.perf_counter()
            if page is not None:  # typed key by key, then Enter (a typed field: dashboard/panel/fields.py)
                field = page.locator(
                    "xpath=//label[normalize-space(.)='LR_NOP']/ancestor::div[.//textarea][1]//textarea"
                ).first
                field.click()
                page.keyboard.press("Control+A")
                page.keyboard.type(str(value))
                page.keyboard.press("Enter")
            else:
                app.panel.learning.agents["NOP"].lr.text.value = f"{value}\n"
            ok = wait(lambda: any(e[3] == value for e in recorder.since(t)), 10)
            if ok:
                applied = next(e[0] for e in recorder.since(t) if e[3] == value)
                lr_applied.append(1000 * (applied - t))
                split(t, applied)
        print("| change | median | max | samples |")
        print("|---|---:|---:|---:|")
        via = "click in the browser" if page is not None else "GUI handle"
        for name, values in (
            (f"Pause ({via}) applied by the game", pause_applied),
            (f"Pause ({via}) until the last epoch ended", pause_stopped),
            (f"Resume ({via}) applied", resume_applied),
            (f"LR_NOP ({'typed in the browser' if page is not None else 'GUI handle'}) applied", lr_applied),
            ("of which: input -> GUI callback (browser, websocket, viser)", click_to_callback),
            ("of which: GUI callback -> applied by the training thread", callback_to_applied),
        ):
            if values:
                print(f"| {name} | {statistics.median(values):.0f} | {max(values):.0f} | {len(values)} |")
        print(
            "\n(The game applies commands before each epoch; a Pause arriving mid-epoch lets that epoch, and "
            "in this core one more, finish.)\n"
        )

        # ------------------------------------------------------------------ 3. memory
        print(f"## 3. Server memory over {args.minutes:g} min of training\n")
        samples: list[tuple[float, float]] = []
        start = time.perf_counter()
        end = start + 60 * args.minutes
        restarts = 0
        while True:
            now = time.perf_counter()
            samples.append((now - start, rss_mb()))
            if now >= end:
                break
            if app.latest.done:
                app.start()
                restarts += 1
            time.sleep(min(10.0, max(0.0, end - now)))
        print("| t (s) | RSS (MB) |")
        print("|---:|---:|")
        for t, r in samples[:: max(1, len(samples) // 12)]:
            print(f"| {t:.0f} | {r:.1f} |")
        warm = [(t, r) for t, r in samples if t >= 60] or samples
        if len(warm) >= 2:
            ts, rs = zip(*warm)
            mt, mr = statistics.fmean(ts), statistics.fmean(rs)
            slope = sum((a - mt) * (b - mr) for a, b in warm) / max(1e-9, sum((a - mt) ** 2 for a in ts))
            print(
                f"\nafter the first minute: {min(rs):.1f} .. {max(rs):.1f} MB, slope {60 * slope:+.2f} "
                "MB/min; "
                f"epochs {app.latest.epoch}, games restarted {restarts}, frames drawn {app.frames}"
            )
    finally:
        app.close()
        if browser is not None and args.part == "all":
            part_clicks(args, browser)
        if browser is not None:
            browser.close()
        if playwright is not None:
            playwright.stop()


if __name__ == "__main__":
    main()
