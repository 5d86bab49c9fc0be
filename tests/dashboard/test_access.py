"""The control token: watchers' messages to the shared GUI are refused and logged, the token unlocks a page,
per-page widgets stay free, and run_dashboard.py generates and prints a token when --host exposes it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import viser
import viser._messages as viser_messages

from dashboard import viser_internals
from dashboard.access import ControlGuard, check_token, new_token
from tests.helpers import deliver

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def test_tokens_must_be_typeable():
    assert check_token("s3cret-token") == "s3cret-token"
    for bad in ("", "two words", " lead", "abc"):
        with pytest.raises(ValueError, match="--control-token"):
            check_token(bad)
    a, b = new_token(), new_token()
    assert a != b and check_token(a) == a


def test_a_watcher_cannot_change_a_shared_value_and_the_attempt_is_logged(server):
    slider = server.gui.add_slider("LR", min=0.0, max=1.0, step=0.01, initial_value=0.5)
    lines: list[str] = []
    guard = ControlGuard(server, "s3cret", log=lines.append)
    guard.install()
    deliver(server, 7, viser_messages.GuiUpdateMessage(slider._impl.uuid, {"value": 0.9}))
    assert slider.value == 0.5
    assert [(r.client_id, r.what) for r in guard.refused] == [(7, "'LR' = 0.9")]
    assert "refused 'LR' = 0.9 from client 7" in lines[-1]
    # a wrong token is refused and logged too; the right one unlocks that page only
    assert not guard.unlock(7, "guess")
    assert "wrong control token" in guard.refused[-1].what
    assert guard.unlock(7, "s3cret") and guard.may_control(7) and not guard.may_control(8)
    deliver(server, 7, viser_messages.GuiUpdateMessage(slider._impl.uuid, {"value": 0.9}))
    assert slider.value == 0.9
    deliver(server, 8, viser_messages.GuiUpdateMessage(slider._impl.uuid, {"value": 0.1}))
    assert slider.value == 0.9 and guard.refused[-1].client_id == 8
    guard.lock(7)
    assert not guard.may_control(7)


def test_uploads_and_button_presses_of_watchers_are_refused(server):
    upload = server.gui.add_upload_button("Load scenario")
    button = server.gui.add_button("Reset")
    guard = ControlGuard(server, "s3cret", log=lambda line: None)
    guard.install()
    start = viser_messages.FileTransferStartUpload(
        source_component_uuid=upload._impl.uuid,
        transfer_uuid="t1",
        filename="evil.json",
        mime_type="application/json",
        part_count=1,
        size_bytes=3,
    )
    deliver(server, 3, start)
    deliver(server, 3, viser_messages.FileTransferPart(upload._impl.uuid, "t1", 0, b"{}\n"))
    assert server.gui._current_file_upload_states == {}  # nothing buffered
    deliver(server, 3, viser_messages.GuiUpdateMessage(button._impl.uuid, {"value": True}))
    whats = [r.what for r in guard.refused]
    assert whats == ["an upload of 'evil.json' (Load scenario)", "'Reset'"]


def test_the_keystrokes_of_one_refused_attempt_are_logged_once(server):
    field = server.gui.add_text("LR_NOP", "0.01", multiline=True)
    lines: list[str] = []
    guard = ControlGuard(server, "s3cret", log=lines.append)
    guard.install()
    for typed in ("0", "0.", "0.5", "0.5\n"):  # a watcher's keys, as its page sends them
        deliver(server, 4, viser_messages.GuiUpdateMessage(field._impl.uuid, {"value": typed}))
    assert field.value == "0.01"
    assert [(r.client_id, r.what) for r in guard.refused] == [(4, "'LR_NOP' = '0'")] and len(lines) == 1
    deliver(server, 5, viser_messages.GuiUpdateMessage(field._impl.uuid, {"value": "9"}))  # another page
    assert [r.client_id for r in guard.refused] == [4, 5]


def test_every_page_is_told_the_shared_inputs_are_read_only(server):
    field = server.gui.add_text("LR_NOP", "0.01", multiline=True)
    button = server.gui.add_button("Start")
    sent: list = []
    viser_internals.rewrite_broadcasts(server, lambda message: sent.append(message) or message)
    ControlGuard(server, "s3cret", log=lambda line: None).install()
    updates = [(m.uuid, m.updates) for m in sent if isinstance(m, viser_messages.GuiUpdateMessage)]
    assert (field._impl.uuid, {"disabled": True}) in updates
    assert all(uuid != button._impl.uuid for uuid, _ in updates)  # a button stays clickable
    sent.clear()
    field.disabled = True  # the server disables it (as for the attention NOP): only its controllers are told
    field.disabled = False
    field.value = "0.02"  # a value reaches every page
    assert [(m.uuid, m.updates) for m in sent] == [(field._impl.uuid, {"value": "0.02"})]
    assert not field.disabled and field.value == "0.02"  # the server's own state is untouched


def test_without_a_token_nothing_is_gated(server):
    slider = server.gui.add_slider("LR", min=0.0, max=1.0, step=0.01, initial_value=0.5)
    guard = ControlGuard(server, None)
    guard.install()
    assert not guard.enabled and guard.may_control(5)
    deliver(server, 5, viser_messages.GuiUpdateMessage(slider._impl.uuid, {"value": 0.2}))
    assert slider.value == 0.2 and guard.refused == []


def _start_dashboard(*args: str):
    proc = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "run_dashboard.py"),
            "--no-train",
            "--no-record",
            "--epochs",
            "50",
            *args,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if not line or "Dashboard:" in line:
            break
    return proc, "".join(lines)


@pytest.mark.parametrize(
    "args, token",
    [(("--host", "0.0.0.0"), None), (("--control-token", "presenter-42"), "presenter-42")],
)
@pytest.mark.slow
def test_run_dashboard_prints_the_control_token(args, token):
    proc, out = _start_dashboard("--port", "0", *args)
    try:
        match = re.search(r"Control token: (\S+)", out)
        assert match, out
        assert match.group(1) == (token or match.group(1)) and len(match.group(1)) >= 8
        assert "Dashboard: http://" in out
    finally:
        proc.terminate()
        proc.communicate(timeout=20)


def test_a_bad_control_token_fails_in_one_line():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "run_dashboard.py"), "--control-token", "a b"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert "--control-token must be" in proc.stderr and "Traceback" not in proc.stderr
