"""Presenter and audience: with a control token, only pages that entered it can change the run.

Without a token (the default on 127.0.0.1) every page controls the run, as before. With one
(``run_dashboard.py --control-token TOKEN``, or a generated one when ``--host`` exposes the page) a page is
a *watcher* until the person types the token into its "Presenter" folder: it gets everything the server
draws (scene, charts, status, replay) and keeps its own per-page view settings, which live in
``client.gui`` (per browser tab), but the shared controls in ``server.gui`` (Start/Pause, parameters,
scenario, uploads, exports, the runs list) refuse it.

A watcher's page shows the shared inputs (typed fields, sliders, dropdowns, checkboxes) read-only, so a
person cannot type into them at all: every page is told they are disabled (a page opened later too), and
only a page that entered the token is told, on its own, which of them the server really disables (the
Learning tab disables γ for the attention NOP); a later change of that is sent to those pages alone. The
buttons stay clickable, so a watcher's click is answered.

The refusal happens where viser receives the browser's messages: the server-level handlers of every
message that acts on a shared GUI element (value updates, button presses and holds, form submits, file
upload parts, command-palette triggers) are wrapped, so a watcher's message never reaches a callback,
never changes the shared value and is never broadcast to the other pages. Its own page is told the value
in force again (so the widget springs back), gets a notification, and the server logs the attempt on
stderr and in ``ControlGuard.refused`` (values sent to one element in a burst, keystroke by keystroke,
count as one attempt). Per-tab widgets (``client.gui``) are handled by each client's own connection and are
not affected.
"""

from __future__ import annotations

import contextlib
import hmac
import inspect
import secrets
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import viser

from dashboard import viser_internals as internals
from dashboard.viser_internals import (
    CommandTriggerMessage,
    FileTransferPart,
    FileTransferStartUpload,
    GuiButtonHoldMessage,
    GuiFormSubmitMessage,
    GuiUpdateMessage,
)

GATED_MESSAGES = (
    GuiUpdateMessage,
    GuiButtonHoldMessage,
    GuiFormSubmitMessage,
    FileTransferStartUpload,
    FileTransferPart,
    CommandTriggerMessage,
)
"""Browser -> server messages that act on the shared GUI (the server-level handlers of these are gated)."""

NOTIFY_EVERY_S = 3.0


def new_token() -> str:
    """A random control token, short enough to read aloud (12 URL-safe characters)."""
    return secrets.token_urlsafe(9)


def check_token(token: str) -> str:
    """The token itself, or ValueError in one line when it could not be typed into the page."""
    if not token or token != token.strip() or any(c.isspace() for c in token):
        raise ValueError("--control-token must be a non-empty word without spaces")
    if len(token) < 4:
        raise ValueError("--control-token must have at least 4 characters")
    return token


@dataclass(frozen=True)
class Refusal:
    """One refused attempt: when, which page (viser client id) and what it tried."""

    time: float
    client_id: int
    what: str


class ControlGuard:
    """Decides which pages may change the run and refuses the others' messages (see the module doc).

    Args:
        server: the viser server; ``install`` wraps its handlers.
        token: the control token; None lets every page control the run (nothing is gated).
        log: where refusals are written (one line each; stderr by default).
    """

    def __init__(
        self, server: viser.ViserServer, token: str | None, log: Callable[[str], None] | None = None
    ):
        self.server = server
        self.token = None if token is None else check_token(token)
        self.log = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.refused: list[Refusal] = []
        self._lock = threading.Lock()
        self._controllers: set[int] = set()
        self._notified: dict[int, float] = {}
        self._status: dict[int, viser.GuiMarkdownHandle] = {}
        self._read_only: set[str] = set()
        """The shared inputs (uuids) a watcher's page shows disabled."""
        self._last_refused: dict[tuple[int, str], float] = {}
        """When a page's value for an element was last refused (one attempt may be many keystrokes)."""

    @property
    def enabled(self) -> bool:
        return self.token is not None

    def may_control(self, client_id: int) -> bool:
        """Whether the page ``client_id`` may change the run."""
        if self.token is None:
            return True
        with self._lock:
            return int(client_id) in self._controllers

    def unlock(self, client_id: int, token: str) -> bool:
        """Give page ``client_id`` control if ``token`` is right (constant-time compare); log a wrong one."""
        if self.token is None:
            return True
        if hmac.compare_digest(str(token).encode(), self.token.encode()):
            with self._lock:
                self._controllers.add(int(client_id))
            self._show_inputs(int(client_id), editable=True)
            self.log(f"dashboard: client {client_id} entered the control token and controls the run")
            return True
        self._refuse(int(client_id), "a wrong control token")
        return False

    def lock(self, client_id: int) -> None:
        """Make page ``client_id`` a watcher again."""
        with self._lock:
            self._controllers.discard(int(client_id))
        self._show_inputs(int(client_id), editable=False)

    @property
    def controllers(self) -> set[int]:
        with self._lock:
            return set(self._controllers)

    # ------------------------------------------------------------------ wiring

    def install(self) -> None:
        """Gate the shared GUI's message handlers and add a Presenter folder to every page that connects."""
        if self.token is None:
            return
        for message_cls in GATED_MESSAGES:
            internals.wrap_message_handlers(self.server, message_cls, self._gate)
        self._read_only = {
            uuid
            for uuid, handle in internals.shared_inputs(self.server).items()
            if not internals.is_button(handle)
        }
        for uuid in self._read_only:  # every page, and every page opened later, shows them disabled ...
            internals.broadcast_gui_values(self.server, uuid, {"disabled": True})
        internals.rewrite_broadcasts(self.server, self._keep_read_only)  # ... whatever the server sets later
        self.server.on_client_connect(self._add_presenter_folder)
        self.server.on_client_disconnect(self._forget)

    # ------------------------------------------------------------------ read-only for watchers

    def _keep_read_only(self, message: object) -> object | None:
        """A broadcast that enables or disables a shared input goes to the controlling pages alone (each on
        its own); the watchers' pages keep it disabled."""
        if not (isinstance(message, GuiUpdateMessage) and message.uuid in self._read_only):
            return message
        if "disabled" not in message.updates:
            return message
        disabled = bool(message.updates["disabled"])
        clients = self.server.get_clients()
        for client_id in self.controllers:
            client = clients.get(client_id)
            if client is not None:
                internals.send_gui_values(client, message.uuid, {"disabled": disabled})
        rest = {name: value for name, value in message.updates.items() if name != "disabled"}
        return internals.gui_update(message.uuid, rest, like=message) if rest else None

    def _show_inputs(self, client_id: int, editable: bool) -> None:
        """Tell page ``client_id`` the shared inputs' state: as the server has them (``editable``), or all
        disabled (a watcher's)."""
        client = self.server.get_clients().get(client_id)
        if client is None:
            return
        inputs = internals.shared_inputs(self.server)
        for uuid in self._read_only:
            handle = inputs.get(uuid)
            if handle is not None:
                internals.send_gui_values(
                    client, uuid, {"disabled": bool(handle.disabled) if editable else True}
                )

    def _gate(self, callback: internals.MessageHandler) -> internals.MessageHandler:
        """``callback`` behind the gate: it runs for a page that may control the run and for a message about
        a page's own widgets; any other message is refused."""
        guard = self
        if inspect.iscoroutinefunction(callback):

            async def gated(client_id, message):
                if guard.may_control(client_id) or not guard._targets_shared(message):
                    return await callback(client_id, message)
                guard._refuse_message(client_id, message)

        else:

            def gated(client_id, message):
                if guard.may_control(client_id) or not guard._targets_shared(message):
                    return callback(client_id, message)
                guard._refuse_message(client_id, message)

        return gated

    # ------------------------------------------------------------------ refusing

    def _targets_shared(self, message: object) -> bool:
        """Whether ``message`` acts on the shared GUI (``server.gui``), not on a page's own widgets."""
        if isinstance(message, FileTransferPart):
            return False  # parts of an upload whose start was refused are ignored by viser anyway
        if isinstance(message, GuiFormSubmitMessage):
            return internals.is_shared_container(self.server, message.uuid)
        if isinstance(message, CommandTriggerMessage):
            return internals.is_shared_command(self.server, message.uuid)
        return self._handle_of(message) is not None

    def _refuse_message(self, client_id: int, message: object) -> None:
        handle = self._handle_of(message)
        if isinstance(message, GuiUpdateMessage) and self._same_attempt(client_id, message, handle):
            self._restore(client_id, message, handle)  # the next keystroke of an attempt already logged
            return
        label = getattr(handle, "label", None) or type(message).__name__
        if isinstance(message, FileTransferStartUpload):
            what = f"an upload of {message.filename!r} ({label})"
        elif isinstance(message, GuiUpdateMessage) and "value" in message.updates:
            value = message.updates["value"]
            what = f"{label!r}" if internals.is_button(handle) else f"{label!r} = {value!r}"
        else:
            what = f"{label!r}"
        self._refuse(client_id, what)
        if isinstance(message, GuiUpdateMessage) and handle is not None:
            self._restore(client_id, message, handle)

    def _refuse(self, client_id: int, what: str) -> None:
        now = time.time()
        with self._lock:
            self.refused.append(Refusal(now, int(client_id), what))
            notify = now - self._notified.get(int(client_id), 0.0) >= NOTIFY_EVERY_S
            if notify:
                self._notified[int(client_id)] = now
        self.log(f"dashboard: refused {what} from client {client_id} (no control token)")
        client = self.server.get_clients().get(client_id)
        if client is not None and notify:
            with contextlib.suppress(Exception):
                client.add_notification(
                    "This page only watches",
                    "Changing the run needs the control token: type it in the Presenter folder.",
                    color="yellow",
                    with_close_button=True,
                    auto_close_seconds=5.0,
                )

    def _same_attempt(self, client_id: int, message: GuiUpdateMessage, handle: object) -> bool:
        """Whether this page's value for this element (``handle``) follows a refused one within
        ``NOTIFY_EVERY_S`` (the keystrokes of one attempt); a button's press is an attempt of its own."""
        if handle is None or internals.is_button(handle):
            return False
        now, key = time.time(), (int(client_id), message.uuid)
        with self._lock:
            last = self._last_refused.get(key)
            self._last_refused[key] = now
        return last is not None and now - last < NOTIFY_EVERY_S

    def _handle_of(self, message: object):
        uuid = getattr(message, "uuid", None) or getattr(message, "source_component_uuid", None)
        if uuid is None:
            return None
        return internals.gui_handle_for(self.server, uuid)

    def _restore(self, client_id: int, message: GuiUpdateMessage, handle) -> None:
        """Tell the refused page the values in force, so its widget shows them again."""
        if internals.is_button(handle):
            return
        current = internals.values_in_force(handle, message.updates)
        client = self.server.get_clients().get(client_id)
        if client is None or not current:
            return
        internals.send_gui_values(client, message.uuid, current)  # to that one page only

    # ------------------------------------------------------------------ the Presenter folder

    def _add_presenter_folder(self, client: viser.ClientHandle) -> None:
        with client.gui.add_folder("Presenter", order=-1000.0):
            status = client.gui.add_markdown(_status_text(False))
            # One-line multiline input, as the typed fields (dashboard.panel.fields): Enter puts a newline in
            # the value, so the newest message carries the whole token and the commit. viser's 50 ms
            # throttle keeps only the newest GUI message, so a button click right after the last keystroke
            # replaces those keystrokes and the server would judge a token cut short.
            field = client.gui.add_text(
                "Control token", initial_value="", multiline=True, hint="Type the token, then Enter"
            )
            unlock = client.gui.add_button("Unlock controls")
        self._status[client.client_id] = status

        def attempt() -> None:
            token = field.value.replace("\r", "").replace("\n", "").strip()
            ok = self.unlock(client.client_id, token)
            field.value = ""
            status.content = _status_text(self.may_control(client.client_id), tried=not ok)

        @field.on_update
        def _(event: viser.GuiEvent) -> None:
            if "\n" in field.value or "\r" in field.value:
                attempt()

        @unlock.on_click
        def _(event: viser.GuiEvent) -> None:
            attempt()

    def _forget(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._controllers.discard(client.client_id)
            self._notified.pop(client.client_id, None)
            self._status.pop(client.client_id, None)
            for key in [key for key in self._last_refused if key[0] == client.client_id]:
                del self._last_refused[key]


def _status_text(controls: bool, tried: bool = False) -> str:
    if controls:
        return "**This page controls the run.**"
    lead = "Wrong token. " if tried else ""
    return (
        f"{lead}**This page watches.** It sees everything and keeps its own view settings; the shared "
        "fields are read-only. To change the run, the scenario or the files, type the control token printed "
        "by `run_dashboard.py`, then Enter."
    )


__all__ = ["ControlGuard", "Refusal", "check_token", "new_token"]
