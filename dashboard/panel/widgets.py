"""What every tab shares: the message line + notification for a refusal, and setting a value quietly."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import viser

T = TypeVar("T")


class Feedback:
    """One per panel: reports refusals and keeps callbacks from reacting to values the server sets."""

    def __init__(self) -> None:
        self._local = threading.local()
        self._questions: dict[int, viser.NotificationHandle] = {}
        """The open "Confirm first" notification of each browser tab (client id)."""

    def report(
        self,
        target: viser.GuiMarkdownHandle,
        message: str,
        event: viser.GuiEvent | None = None,
        error: bool = True,
    ) -> None:
        """Show ``message`` in ``target`` (a markdown line) and notify the browser that caused it."""
        target.content = ("⚠ " if error else "") + message
        client = event.client if event is not None else None
        if client is not None and error:
            with contextlib.suppress(Exception):  # a client that just closed its tab
                client.add_notification("Not applied", message, color="red", auto_close_seconds=8.0)

    def ask(
        self, target: viser.GuiMarkdownHandle, question: str, event: viser.GuiEvent | None = None
    ) -> None:
        """Show ``question`` in ``target`` and as a notification to the browser that caused it (a value that
        waits for the person to confirm it)."""
        target.content = "❓ " + question
        client = event.client if event is not None else None
        if client is not None:
            self.drop_question(event)
            with contextlib.suppress(Exception):
                self._questions[client.client_id] = client.add_notification(
                    "Confirm first", question, color="yellow", auto_close_seconds=15.0
                )

    def drop_question(self, event: viser.GuiEvent | None) -> None:
        """Close the question notified to the browser that caused ``event`` (it was answered)."""
        client = event.client if event is not None else None
        question = self._questions.pop(client.client_id, None) if client is not None else None
        if question is not None:
            with contextlib.suppress(Exception):
                question.remove()

    def guarded(self, fn: Callable[[viser.GuiEvent], None]) -> Callable[[viser.GuiEvent], None]:
        """Skip a callback that fires because another callback set this element (slider <-> field)."""

        def wrapper(event: viser.GuiEvent) -> None:
            if getattr(self._local, "syncing", False):
                return
            fn(event)

        return wrapper

    def set_quietly(self, handle: viser.GuiInputHandle[Any], value: Any) -> None:
        """Set an element's value without running its callbacks' effects (they see ``syncing``)."""
        self._local.syncing = True
        try:
            handle.value = value
        finally:
            self._local.syncing = False
