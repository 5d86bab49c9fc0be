"""``run_dashboard.py``: every option documented, bad input refused in one line, the printed URL is real."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "run_dashboard.py"


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT
    )


def test_help_documents_every_option():
    out = run("--help").stdout
    for option in (
        "--port",
        "--host",
        "--scenario",
        "--algo",
        "--seed",
        "--no-train",
        "--epochs",
        "--fps",
        "--torch-threads",
        "--runs-root",
        "--no-record",
        "--resume",
        "--no-uav",
        "--fly-uav",
        "--training-nice",
        "--wind",
        "--wind-any",
        "--no-fly",
        "--no-fly-clearance",
    ):
        assert re.search(rf"^\s+{option}\b.*\n?.*\S", out, flags=re.MULTILINE), option
    assert "gf-dueling" in out and "gf-dqn" in out and "127.0.0.1" in out and "exposes" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (("--scenario", "/no/such/file.json"), "no such file"),
        (("--epochs", "0"), "argument --epochs: must be >= 1, got 0"),
        (("--algo", "dqn"), "invalid choice"),
        (("--resume", "/no/such/run"), "no such run folder"),
        (("--training-nice", "20"), "--training-nice must be between 0 and 19, got 20"),
    ],
)
@pytest.mark.slow
def test_bad_options_fail_in_one_line(args, message):
    proc = run(*args)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def start(*args: str):
    proc = subprocess.Popen(
        [sys.executable, str(SCRIPT), "--no-train", "--no-record", "--epochs", "50", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + 60
    url = None
    while time.monotonic() < deadline and url is None:
        line = proc.stdout.readline()
        match = re.search(r"Dashboard: (http://\S+)", line)
        url = match.group(1) if match else None
    return proc, url


@pytest.mark.slow
def test_prints_the_real_url_even_when_the_port_is_taken():
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc, url = start("--port", str(port))
        try:
            assert url is not None and url.startswith("http://127.0.0.1:")
            assert url != f"http://127.0.0.1:{port}"  # viser moved on to a free port; the URL says which
            with urllib.request.urlopen(url, timeout=10) as response:
                assert response.status == 200
        finally:
            proc.terminate()
            proc.wait(20)


@pytest.mark.slow
def test_exposing_the_dashboard_prints_a_warning():
    proc, url = start("--host", "0.0.0.0", "--port", "0")
    try:
        assert url is not None
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "WARNING" in err and "exposed" in err
