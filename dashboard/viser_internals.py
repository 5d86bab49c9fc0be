"""The one place the dashboard touches viser's private API, as small typed functions.

viser's public API draws, reads widgets and broadcasts; three things the dashboard needs have no public
form in viser 1.1.x:

- sending a message to one browser tab only (a tab's own visibility of a shared node, the values in force
  for a refused widget): the client's websocket connection;
- seeing the browser's messages before the shared GUI acts on them (the control token refuses a
  watcher's): the server's table of incoming-message handlers;
- telling which element a message is about, and running a script once in every page: the GUI's tables of
  elements and its websocket interface;
- seeing what the server broadcasts before it is sent (a watcher's page keeps the shared inputs read-only
  while the server enables one): the server's websocket interface.

Everything else in ``dashboard/`` calls these functions. They were written for ``PINNED``;
``tests/dashboard/test_viser_internals.py`` checks that every private name used here exists in the
installed viser with the shape expected, and names the one that does not.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Coroutine, Iterable
from typing import Any

import viser
import viser._messages as _messages

PINNED = "viser>=1.1.1,<1.2"
"""The viser versions these functions were written for (``pyproject.toml`` pins the same range)."""


def _message_class(name: str) -> type:
    """viser's message class ``name``, or ImportError naming it and the pinned range."""
    try:
        return getattr(_messages, name)
    except AttributeError:
        raise ImportError(
            f"viser {viser.__version__} has no viser._messages.{name}; the dashboard needs {PINNED}"
        ) from None


GuiUpdateMessage = _message_class("GuiUpdateMessage")
"""A widget's properties changed (``uuid``, ``updates``: {property: value}); both directions."""
GuiButtonHoldMessage = _message_class("GuiButtonHoldMessage")
"""A button is being held (``uuid``)."""
GuiFormSubmitMessage = _message_class("GuiFormSubmitMessage")
"""A form was submitted (``uuid``: the form's container)."""
FileTransferStartUpload = _message_class("FileTransferStartUpload")
"""An upload begins (``source_component_uuid``: the upload button, ``filename``)."""
FileTransferPart = _message_class("FileTransferPart")
"""One part of an upload (``source_component_uuid``)."""
CommandTriggerMessage = _message_class("CommandTriggerMessage")
"""A command-palette entry was triggered (``uuid``)."""
_SetSceneNodeVisibilityMessage = _message_class("SetSceneNodeVisibilityMessage")
_RunJavascriptMessage = _message_class("RunJavascriptMessage")
_SetPanelPositionMessage = _message_class("GuiSetPanelPositionMessage")
_SetPanelWidthMessage = _message_class("GuiSetPanelWidthMessage")
_SetPanelHeightMessage = _message_class("GuiSetPanelHeightMessage")

MessageHandler = Callable[[int, Any], "None | Coroutine[Any, Any, None]"]
"""A server-level handler of a browser's message: (client id, message), plain or async."""


# ---------------------------------------------------------------------------------------------- sending


def send_to_client(client: viser.ClientHandle, message: object) -> None:
    """Queue ``message`` (one of viser's messages) for this one browser tab; viser's handles only
    broadcast. Nothing happens for a tab that just closed."""
    with contextlib.suppress(Exception):
        client._websock_connection.queue_message(message)  # noqa: SLF001  (no public per-client send)


def send_node_visibility(client: viser.ClientHandle, name: str, visible: bool) -> None:
    """Show or hide the scene node ``name`` in this one browser tab (the others keep theirs)."""
    send_to_client(client, _SetSceneNodeVisibilityMessage(name, visible))


def send_gui_values(client: viser.ClientHandle, uuid: str, values: dict[str, Any]) -> None:
    """Tell this one browser tab the element ``uuid``'s ``values`` ({property: value})."""
    send_to_client(client, GuiUpdateMessage(uuid, values))


def broadcast_gui_values(server: viser.ViserServer, uuid: str, values: dict[str, Any]) -> None:
    """Tell every page, and every page opened later, the element ``uuid``'s ``values`` ({property: value})
    without changing the server's own state of it (its handle keeps its values)."""
    server.gui._websock_interface.queue_message(GuiUpdateMessage(uuid, values))  # noqa: SLF001


def run_javascript(gui: viser.GuiApi, source: str) -> None:
    """Run ``source`` in every page of ``gui`` (``server.gui``: every page now and every page opened later,
    in the order of the other messages)."""
    gui._websock_interface.queue_message(_RunJavascriptMessage(source=source))  # noqa: SLF001


def float_panel_in_tab(
    client: viser.ClientHandle,
    gui: viser.GuiApi,
    panel: viser.PanelHandle,
    x: float,
    y: float,
    width: float,
    height: float | None = None,
) -> None:
    """Float the shared panel ``panel`` (of ``gui``: ``server.gui``) at (``x``, ``y``) with ``width`` and
    ``height`` (None: as tall as its content) in this one browser tab (viser's placement commands go to
    every page). The commands carry ``gui``'s run id and newer counters than any placement before, so the
    page applies them over the shared placement whichever of the two it receives first."""
    uuid = panel._placement_uuid  # noqa: SLF001  (no public per-client placement)
    run_id = gui._layout_run_id  # noqa: SLF001
    counters = [gui._next_layout_counter() for _ in range(3)]  # noqa: SLF001
    position = {"kind": "float", "x": float(x), "y": float(y)}
    tall = None if height is None else float(height)
    send_to_client(client, _SetPanelPositionMessage(uuid, position, counters[0], run_id))
    send_to_client(client, _SetPanelWidthMessage(uuid, float(width), counters[1], run_id))
    send_to_client(client, _SetPanelHeightMessage(uuid, tall, counters[2], run_id))


# ---------------------------------------------------------------------------------------------- receiving


def wrap_message_handlers(
    server: viser.ViserServer, message_cls: type, wrap: Callable[[MessageHandler], MessageHandler]
) -> None:
    """Replace each server-level handler of ``message_cls`` (those of the shared GUI) by ``wrap(handler)``,
    which then decides whether a browser's message reaches it. Per-tab widgets (``client.gui``) are handled
    by each client's own connection and are not affected."""
    websock = server._websock_server  # noqa: SLF001  (viser has no hook for incoming messages)
    handlers = websock._incoming_handlers  # noqa: SLF001
    handlers[message_cls] = [wrap(callback) for callback in handlers.get(message_cls, [])]


def rewrite_broadcasts(server: viser.ViserServer, rewrite: Callable[[Any], Any | None]) -> None:
    """Pass every message the server broadcasts (to all pages, and kept for the pages opened later) through
    ``rewrite``, which returns the message to send, another one, or None to send nothing. Messages to one
    tab (``send_to_client``) do not pass through it."""
    websock = server._websock_server  # noqa: SLF001  (viser has no hook for outgoing messages)
    queue = websock.queue_message

    def queue_rewritten(message: Any) -> None:
        message = rewrite(message)
        if message is not None:
            queue(message)

    websock.queue_message = queue_rewritten  # type: ignore[method-assign]


def gui_update(uuid: str, updates: dict[str, Any], like: Any | None = None) -> Any:
    """A GUI update message (``uuid``, ``updates``) addressed as ``like`` is (the page it skips, if any)."""
    message = GuiUpdateMessage(uuid, updates)
    excluded = getattr(like, "excluded_self_client", None)
    if excluded is not None:
        message.excluded_self_client = excluded
    return message


# ---------------------------------------------------------------------------------------------- elements


def gui_handle_for(server: viser.ViserServer, uuid: str) -> viser.GuiInputHandle[Any] | None:
    """The shared GUI's (``server.gui``) input element ``uuid`` (None: not one of them)."""
    return server.gui._gui_input_handle_from_uuid.get(uuid)  # noqa: SLF001


def is_shared_container(server: viser.ViserServer, uuid: str) -> bool:
    """Whether ``uuid`` is a container (a form, a folder) of the shared GUI."""
    return uuid in server.gui._container_handle_from_uuid  # noqa: SLF001


def is_shared_command(server: viser.ViserServer, uuid: str) -> bool:
    """Whether ``uuid`` is a command-palette entry of the shared GUI."""
    return uuid in server.gui._command_handle_from_uuid  # noqa: SLF001


def shared_inputs(server: viser.ViserServer) -> dict[str, viser.GuiInputHandle[Any]]:
    """The shared GUI's (``server.gui``) input elements by uuid, buttons included."""
    return dict(server.gui._gui_input_handle_from_uuid)  # noqa: SLF001


def is_button(handle: object) -> bool:
    """Whether the element ``handle`` is a button (its value is a click, not a state)."""
    return bool(getattr(getattr(handle, "_impl", None), "is_button", False))


def values_in_force(handle: viser.GuiInputHandle[Any], names: Iterable[str]) -> dict[str, Any]:
    """The server's values of the element's properties ``names`` (those it keeps: ``value`` ...)."""
    state = handle._impl  # noqa: SLF001
    return {name: getattr(state, name) for name in names if hasattr(state, name)}


__all__ = [
    "PINNED",
    "float_panel_in_tab",
    "broadcast_gui_values",
    "gui_update",
    "rewrite_broadcasts",
    "shared_inputs",
    "CommandTriggerMessage",
    "FileTransferPart",
    "FileTransferStartUpload",
    "GuiButtonHoldMessage",
    "GuiFormSubmitMessage",
    "GuiUpdateMessage",
    "MessageHandler",
    "gui_handle_for",
    "is_button",
    "is_shared_command",
    "is_shared_container",
    "run_javascript",
    "send_gui_values",
    "send_node_visibility",
    "send_to_client",
    "values_in_force",
    "wrap_message_handlers",
]
