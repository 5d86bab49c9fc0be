"""Benchmark several browser tabs on one dashboard: do they stay consistent, what do they cost?

    python bench/bench_clients.py                     # 5 tabs, 5 minutes, paper scenario
    python bench/bench_clients.py --clients 2 --minutes 1

Figures printed (no assertions):

1. Training speed: the game's env steps/s (from its own clock, history ``wall_s``) over the run with the
   tabs connected, against the same game headless (``StackelbergGame.run``, same seed) for the same number
   of epochs. A finished game is restarted (Reset + Start) so training never stops.
2. Server memory: the dashboard process's resident set size every 10 s, its growth after the first minute.
3. Consistency: every 30 s the game is paused, and each tab's status text (epoch) and the fingerprints of
   the shared scene's route and sinks are read from each page; all tabs must show the server's epoch and
   the same scene. Then training resumes.

The tabs are pages of one headless Chromium (each in its own browser context, like separate visitors);
Chromium renders WebGL in software on a machine without a GPU, which costs CPU the training then lacks.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.bench_dashboard import CHROMIUM, CHROMIUM_ARGS, chromium_pids, cpu_seconds, rss_mb  # noqa: E402

POINTS_HASH = """(name) => {
  const tree = window.__viserSceneTree;
  const node = tree && tree.getState()[name];
  const p = node && node.message && node.message.props && node.message.props.points;
  if (!p) return null;
  const bytes = p.buffer ? new Uint8Array(p.buffer, p.byteOffset, p.byteLength)
                         : new TextEncoder().encode(JSON.stringify(p));
  let h = 0;
  for (let i = 0; i < bytes.length; i++) h = (h * 31 + bytes[i]) >>> 0;
  return `${bytes.length}:${h}`;
}"""


def page_epoch(page) -> int | None:
    text = page.locator("p", has_text="Epoch:").first.inner_text()
    m = re.search(r"Epoch:\s*(\d+)", text)
    return int(m.group(1)) if m else None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=5)
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--check-every", type=float, default=30.0, help="seconds between consistency checks")
    args = parser.parse_args(argv)

    import torch
    from playwright.sync_api import sync_playwright

    from core.game.events import Pause, Resume
    from core.game.game import StackelbergGame
    from core.model.params import GameParams
    from core.model.scenario import paper_scenario
    from dashboard.app import DashboardApp, DashboardConfig

    torch.set_num_threads(1)
    scenario = paper_scenario(0)
    game_params = GameParams()
    app = DashboardApp(
        DashboardConfig(
            port=0, scenario=scenario, game=game_params, autostart=False, baseline_time_limit_s=2.0
        )
    )
    app.trainer.wait_ready(60)
    rss0 = rss_mb()
    samples: list[tuple[float, float]] = []
    checks: list[tuple[float, int, list[int | None], bool]] = []
    games = []  # (epochs, wall_s, env steps) of each game played
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        pages = []
        for _ in range(args.clients):
            context = browser.new_context(viewport={"width": 1440, "height": 900})
            page = context.new_page()
            page.set_default_timeout(120_000)
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserSceneTree && window.__viserSceneTree.getState()['/uav/model']"
            )
            pages.append(page)
        print(f"{len(pages)} tabs connected; server RSS {rss_mb():.0f} MB (before the tabs {rss0:.0f} MB)")
        browser_pids = chromium_pids()
        cpu_b0, cpu_s0 = cpu_seconds(browser_pids), cpu_seconds([os.getpid()])
        app.start()
        start = time.monotonic()
        next_sample = next_check = start
        while time.monotonic() - start < args.minutes * 60:
            now = time.monotonic()
            snap = app.latest
            if snap is not None and snap.done:
                g = app.trainer.game
                games.append((snap.epoch, g.result().wall_s, g.env_steps))
                app.reset(autostart=True)
                time.sleep(1.0)
            if now >= next_sample:
                samples.append((now - start, rss_mb()))
                next_sample += 10.0
            if now >= next_check and now - start > 5:
                next_check += args.check_every
                app.post(Pause())
                deadline = time.monotonic() + 10
                while not (app.latest and app.latest.paused) and time.monotonic() < deadline:
                    time.sleep(0.05)
                time.sleep(3.0)  # let the drawing loop and every tab catch up
                epoch = app.latest.epoch
                epochs = [page_epoch(pg) for pg in pages]
                hashes = [
                    (pg.evaluate(POINTS_HASH, "/uav/route"), pg.evaluate(POINTS_HASH, "/wsn/sinks"))
                    for pg in pages
                ]
                same = all(e == epoch for e in epochs) and len(set(hashes)) == 1
                checks.append((now - start, epoch, epochs, same))
                print(
                    f"t={now - start:6.0f} s: server epoch {epoch}, tabs {epochs}, "
                    f"same scene: {len(set(hashes)) == 1}"
                )
                app.post(Resume())
            time.sleep(0.2)
        snap = app.latest
        g = app.trainer.game
        games.append((snap.epoch, g.result().wall_s, g.env_steps))
        cpu_b1, cpu_s1 = cpu_seconds(browser_pids), cpu_seconds([os.getpid()])
        elapsed = time.monotonic() - start
        browser.close()
    app.close()

    epochs = sum(e for e, _, _ in games)
    steps = sum(st for _, _, st in games)
    wall = sum(w for _, w, _ in games)
    rate = steps / wall if wall else float("nan")
    # The same work headless: the first game's epochs, same seed, same thread count (identical trajectory).
    first_epochs, first_wall, first_steps = games[0]
    headless = StackelbergGame(scenario, "gf-dueling", seed=0, game=game_params)
    while headless.epoch < first_epochs and headless.step():
        pass
    h_wall = headless.result().wall_s
    h_rate = headless.env_steps / h_wall
    first_rate = first_steps / first_wall
    print()
    print(f"| measurement ({args.clients} tabs, {args.minutes:g} min, paper scenario) | result |")
    print("|---|---|")
    print(f"| games played (restarted when done) | {len(games)} ({epochs} epochs) |")
    print(
        f"| training speed, first game ({first_epochs} epochs) with the tabs vs the same epochs headless "
        f"(1 torch thread) | {first_rate:,.0f} vs {h_rate:,.0f} steps/s ({first_rate / h_rate * 100:.0f} %) |"
    )
    print(f"| training speed over the whole run with the tabs | {rate:,.0f} steps/s |")
    if samples:
        after = [m for t, m in samples if t >= 60]
        slope = (after[-1] - after[0]) / ((len(after) - 1) * 10 / 60) if len(after) > 1 else float("nan")
        print(
            f"| server RSS: before tabs, start, end, max | {rss0:.0f}, {samples[0][1]:.0f}, "
            f"{samples[-1][1]:.0f}, {max(m for _, m in samples):.0f} MB |"
        )
        print(f"| server RSS growth after the first minute | {slope:+.1f} MB/min |")
    print(
        f"| consistency checks (paused; every tab's epoch and scene = the server's) | "
        f"{sum(c[3] for c in checks)} of {len(checks)} consistent |"
    )
    print(
        f"| CPU over the run: server process, Chromium | {(cpu_s1 - cpu_s0) / elapsed * 100:.0f} %, "
        f"{(cpu_b1 - cpu_b0) / elapsed * 100:.0f} % of one core |"
    )


if __name__ == "__main__":
    main()
