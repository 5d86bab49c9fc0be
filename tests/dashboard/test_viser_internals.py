"""viser's private names that ``dashboard.viser_internals`` relies on exist in the installed viser with the
shape it expects; a failure names the missing internal and the viser range the adapter was written for.

Without a browser: a server on a free port and one websocket client standing in for a page.
"""

from __future__ import annotations

import ast
import dataclasses
import re
import threading
from pathlib import Path

import msgspec
import pytest
import viser
import viser._messages as messages
from packaging.specifiers import SpecifierSet
from websockets.sync.client import connect

from dashboard import viser_internals

ROOT = Path(__file__).resolve().parents[2]
ADAPTER = ROOT / "dashboard" / "viser_internals.py"

MESSAGE_FIELDS = {
    "GuiUpdateMessage": ("uuid", "updates"),
    "GuiButtonHoldMessage": ("uuid",),
    "GuiFormSubmitMessage": ("uuid",),
    "FileTransferStartUpload": ("source_component_uuid", "filename"),
    "FileTransferPart": ("source_component_uuid",),
    "CommandTriggerMessage": ("uuid",),
    "SetSceneNodeVisibilityMessage": ("name", "visible"),
    "RunJavascriptMessage": ("source",),
    "GuiSetPanelPositionMessage": ("uuid", "position", "counter", "run_id"),
    "GuiSetPanelWidthMessage": ("uuid", "width", "counter", "run_id"),
    "GuiSetPanelHeightMessage": ("uuid", "height", "counter", "run_id"),
}
"""The message classes of ``viser._messages`` the adapter uses, and the fields it reads or fills."""

PRIVATE_ATTRIBUTES = {
    "_websock_server": "ViserServer._websock_server (the server's websocket side)",
    "_incoming_handlers": "WebsockServer._incoming_handlers (message class -> handlers)",
    "_websock_connection": "ClientHandle._websock_connection (one page's connection)",
    "_websock_interface": "GuiApi._websock_interface (where the GUI's messages go)",
    "_gui_input_handle_from_uuid": "GuiApi._gui_input_handle_from_uuid (uuid -> input element)",
    "_container_handle_from_uuid": "GuiApi._container_handle_from_uuid (uuid -> container)",
    "_command_handle_from_uuid": "GuiApi._command_handle_from_uuid (uuid -> command-palette entry)",
    "_impl": "an element's _impl (its server-side state: uuid, value, is_button)",
    "_placement_uuid": "PanelHandle._placement_uuid (the uuid a panel's placement commands name)",
    "_layout_run_id": "GuiApi._layout_run_id (the run id placement commands carry)",
    "_next_layout_counter": "GuiApi._next_layout_counter() (the placement commands' counter)",
}
"""Every private attribute the adapter reads, and what it is."""


def broken(what: str, why: str) -> str:
    return (
        f"viser internal {what} {why} in the installed viser {viser.__version__}; "
        f"dashboard/viser_internals.py is written for {viser_internals.PINNED} (pyproject.toml's pin)"
    )


def attribute(owner: object, name: str):
    if not hasattr(owner, name):
        pytest.fail(broken(PRIVATE_ATTRIBUTES[name], "is missing"))
    return getattr(owner, name)


def check_queue(owner: object, name: str) -> None:
    if not callable(getattr(attribute(owner, name), "queue_message", None)):
        pytest.fail(broken(PRIVATE_ATTRIBUTES[name], "has no queue_message()"))


def check_table(owner: object, name: str, uuid: str | None = None) -> dict:
    table = attribute(owner, name)
    if not isinstance(table, dict):
        pytest.fail(broken(PRIVATE_ATTRIBUTES[name], f"is a {type(table).__name__}, not a dict"))
    if uuid is not None and uuid not in table:
        pytest.fail(broken(PRIVATE_ATTRIBUTES[name], "does not list the element just added"))
    return table


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def test_the_pin_is_the_projects_and_the_installed_viser_is_in_it():
    pin = re.search(r'"(viser[<>=!~][^"]*)"', (ROOT / "pyproject.toml").read_text())
    assert pin is not None, "pyproject.toml no longer names viser"
    assert pin.group(1) == viser_internals.PINNED, (
        f"pyproject.toml pins {pin.group(1)}, dashboard/viser_internals.py was written for "
        f"{viser_internals.PINNED}: check the adapter against the new range, then update PINNED"
    )
    specifier = SpecifierSet(viser_internals.PINNED.removeprefix("viser"))
    assert viser.__version__ in specifier, (
        f"viser {viser.__version__} is installed; the dashboard is pinned to {viser_internals.PINNED}"
    )


@pytest.mark.parametrize("name", sorted(MESSAGE_FIELDS))
def test_every_message_class_exists_with_its_fields(name):
    cls = getattr(messages, name, None)
    if cls is None:
        pytest.fail(broken(f"viser._messages.{name}", "is missing"))
    if not dataclasses.is_dataclass(cls):
        pytest.fail(broken(f"viser._messages.{name}", "is no longer a dataclass"))
    fields = {f.name for f in dataclasses.fields(cls)}
    for field in MESSAGE_FIELDS[name]:
        if field not in fields:
            pytest.fail(broken(f"viser._messages.{name}.{field}", "is missing"))


def test_the_adapter_uses_no_private_name_left_unchecked():
    """Every ``._name`` in the adapter and every ``_messages.Name`` it looks up is checked here."""
    tree = ast.parse(ADAPTER.read_text())
    private = {
        node.attr
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
    }
    assert private <= set(PRIVATE_ATTRIBUTES), f"unchecked: {sorted(private - set(PRIVATE_ATTRIBUTES))}"
    looked_up = {
        node.args[0].value
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and getattr(node.func, "id", None) == "_message_class"
        and isinstance(node.args[0], ast.Constant)
    }
    assert looked_up and looked_up <= set(MESSAGE_FIELDS), (
        f"unchecked: {sorted(looked_up - set(MESSAGE_FIELDS))}"
    )


def test_the_server_keeps_its_handlers_and_elements_where_the_adapter_looks(server):
    handlers = check_table(attribute(server, "_websock_server"), "_incoming_handlers")
    for name in ("GuiUpdateMessage", "FileTransferStartUpload", "FileTransferPart"):
        callbacks = handlers.get(getattr(messages, name))
        if not isinstance(callbacks, list) or not callbacks:
            pytest.fail(broken(f"the server-level handlers of {name}", "are not a non-empty list"))
    gui = server.gui
    check_queue(gui, "_websock_interface")
    slider = gui.add_slider("x", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    button = gui.add_button("press")
    with gui.add_folder("folder") as folder:
        pass
    inputs = check_table(gui, "_gui_input_handle_from_uuid")
    check_table(gui, "_container_handle_from_uuid")
    check_table(gui, "_command_handle_from_uuid")
    state = attribute(slider, "_impl")
    for field in ("uuid", "value", "is_button"):
        if not hasattr(state, field):
            pytest.fail(broken(f"{PRIVATE_ATTRIBUTES['_impl']}.{field}", "is missing"))
    check_table(gui, "_gui_input_handle_from_uuid", state.uuid)
    check_table(gui, "_container_handle_from_uuid", attribute(folder, "_impl").uuid)
    # and the adapter reads them as the dashboard expects
    assert inputs[state.uuid] is slider
    assert viser_internals.gui_handle_for(server, state.uuid) is slider
    assert viser_internals.gui_handle_for(server, "no such element") is None
    assert viser_internals.is_button(button) and not viser_internals.is_button(slider)
    assert viser_internals.values_in_force(slider, {"value": 0.9, "not a property": 1}) == {"value": 0.5}
    assert viser_internals.is_shared_container(server, folder._impl.uuid)
    assert not viser_internals.is_shared_command(server, state.uuid)
    assert viser_internals.shared_inputs(server)[state.uuid] is slider


def test_what_the_server_broadcasts_passes_through_a_rewrite():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        check_queue(server, "_websock_server")
        slider = server.gui.add_slider("x", min=0.0, max=1.0, step=0.1, initial_value=0.5)
        seen: list = []
        viser_internals.rewrite_broadcasts(
            server, lambda m: seen.append(m) if getattr(m, "uuid", None) == "gone" else m
        )
        viser_internals.rewrite_broadcasts(server, lambda m: seen.append(m) or m)  # sees them first
        slider.disabled = True  # a handle's update goes through the server's websocket side
        viser_internals.broadcast_gui_values(server, "gone", {"disabled": True})
        updates = [(m.uuid, m.updates) for m in seen if isinstance(m, messages.GuiUpdateMessage)]
        assert updates[:3] == [
            (slider._impl.uuid, {"disabled": True}),
            ("gone", {"disabled": True}),
            ("gone", {"disabled": True}),  # the inner rewrite saw it too, and sent nothing
        ]
        assert viser_internals.gui_update("u", {"value": 1}).updates == {"value": 1}
    finally:
        server.stop()


def test_a_page_has_its_own_connection(server):
    connected = threading.Event()
    clients: list[viser.ClientHandle] = []

    def on_connect(client: viser.ClientHandle) -> None:
        clients.append(client)
        connected.set()

    server.on_client_connect(on_connect)
    camera = {
        "type": "ViewerCameraMessage",
        **dict(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 10.0), fov=1.0, near=0.1, far=100.0),
        **dict(image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0)),
    }
    url = f"ws://127.0.0.1:{server.get_port()}"
    with connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
        ws.send(msgspec.msgpack.encode(camera))  # viser counts a page as connected at its first camera
        assert connected.wait(20), "no page connected"
        client = clients[0]
        check_queue(client, "_websock_connection")
        viser_internals.send_node_visibility(client, "/a/node", False)  # reaches its queue, raises nothing
        # a shared panel floated in this page alone: position, width and height, newer than the shared ones
        panel = server.gui.add_panel()
        panel.add_tab("t")
        attribute(panel, "_placement_uuid")
        before = attribute(server.gui, "_next_layout_counter")()
        if not isinstance(attribute(server.gui, "_layout_run_id"), str):
            pytest.fail(broken(PRIVATE_ATTRIBUTES["_layout_run_id"], "is not a string"))
        sent: list = []
        queue = client._websock_connection.queue_message
        client._websock_connection.queue_message = lambda m: (sent.append(m), queue(m))
        try:
            viser_internals.float_panel_in_tab(client, server.gui, panel, 8.0, 16.0, 300.0)
        finally:
            client._websock_connection.queue_message = queue
        assert [type(m).__name__ for m in sent] == [
            "GuiSetPanelPositionMessage",
            "GuiSetPanelWidthMessage",
            "GuiSetPanelHeightMessage",
        ]
        assert sent[0].position == {"kind": "float", "x": 8.0, "y": 16.0} and sent[1].width == 300.0
        assert sent[2].height is None  # as tall as its content
        assert all(m.uuid == panel._placement_uuid and m.counter > before for m in sent)
        assert all(m.run_id == server.gui._layout_run_id for m in sent)
