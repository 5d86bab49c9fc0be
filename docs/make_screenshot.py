"""Take the README's dashboard screenshot: `python docs/make_screenshot.py` writes docs/images/dashboard.png.

It starts the dashboard as a user would (``python run_dashboard.py --port P --host 127.0.0.1 --seed 0``, no
run folders written), lets it train until the page shows a route and the limbic-vs-central comparison,
opens the page in headless Chromium at 1440 x 900 (or ``--size 1280x720``; Debian's /usr/bin/chromium
through Playwright; never ``playwright install``), saves the picture and stops the server. A picture over
``--max-kb`` is saved with a 256-colour palette instead.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]

# True once the route's node has points that are not all zero (it starts as zero-length segments).
ROUTE_DRAWN = """() => {
  const tree = window.__viserSceneTree;
  const node = tree && tree.getState()['/uav/route'];
  const p = node && node.message && node.message.props && node.message.props.points;
  if (!p || !p.buffer) return false;
  const f = new Float32Array(p.buffer, p.byteOffset, p.byteLength / 4);
  return f.some((v) => v !== 0);
}"""


def start_dashboard(port: int, timeout_s: float) -> tuple[subprocess.Popen, str]:
    """Start run_dashboard.py; return the process and the URL it prints."""
    cmd = [
        sys.executable,
        str(ROOT / "run_dashboard.py"),
        "--port",
        str(port),
        "--host",
        "127.0.0.1",
        "--seed",
        "0",
        "--no-record",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True, bufsize=1)
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    for line in proc.stdout:
        print(f"dashboard: {line.rstrip()}")
        found = re.search(r"Dashboard: (http\S+)", line)
        if found:
            # Keep reading its output so that a full pipe never blocks the server.
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
            return proc, found.group(1)
        if time.monotonic() > deadline:
            break
    stop_dashboard(proc)
    raise RuntimeError("the dashboard did not print its URL")


def stop_dashboard(proc: subprocess.Popen) -> None:
    """Ctrl-C, as a person stops it (the app closes cleanly); kill it if it does not end."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def epoch_in_page(page) -> int:
    found = re.search(r"Epoch:\s*(\d+)", page.locator("body").inner_text())
    return int(found.group(1)) if found else 0


def window_size(text: str) -> tuple[int, int]:
    """argparse type: WIDTHxHEIGHT in pixels, e.g. 1280x720."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT, e.g. 1280x720; got {text!r}") from None
    if w < 320 or h < 240:
        raise argparse.ArgumentTypeError(f"must be at least 320x240, got {text!r}")
    return w, h


def take(url: str, out: Path, min_epochs: int, timeout_s: float, size: tuple[int, int] = (1440, 900)) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.set_default_timeout(timeout_s * 1000)
            page.goto(url)
            page.get_by_role("tab", name="UAV").wait_for()  # the control panel is built
            page.wait_for_function(ROUTE_DRAWN)  # the scene has a route
            page.wait_for_function("() => document.body.innerText.includes('Energy saving of the game')")
            deadline = time.monotonic() + timeout_s
            while epoch_in_page(page) < min_epochs and time.monotonic() < deadline:
                time.sleep(0.5)
            print(f"epoch {epoch_in_page(page)} in the page")
            time.sleep(2.0)  # the last route and the charts settle into the frame
            for button in page.locator(".mantine-Notification-closeButton").all():
                with contextlib.suppress(Exception):
                    button.click(timeout=2000)
            time.sleep(1.0)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
        finally:
            browser.close()


def shrink(out: Path, max_kb: int) -> None:
    """Save a picture larger than ``max_kb`` with a 256-colour palette (lossless for text, small)."""
    if out.stat().st_size <= max_kb * 1024:
        return
    from PIL import Image

    with Image.open(out) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(out, optimize=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8097, help="port to serve on (default 8097)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "dashboard.png")
    parser.add_argument("--epochs", type=int, default=60, help="epochs to train before the picture (60)")
    parser.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for each step (180)")
    parser.add_argument("--max-kb", type=int, default=480, help="largest picture kept as it is (480 KB)")
    parser.add_argument(
        "--size", type=window_size, default=(1440, 900), help="browser window, WIDTHxHEIGHT (1440x900)"
    )
    args = parser.parse_args(argv)
    proc, url = start_dashboard(args.port, args.timeout)
    try:
        take(url, args.out, args.epochs, args.timeout, args.size)
    finally:
        stop_dashboard(proc)
    shrink(args.out, args.max_kb)
    print(f"wrote {args.out} ({args.out.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
