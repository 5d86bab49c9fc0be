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
