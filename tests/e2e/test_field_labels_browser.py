"""The typed fields by their labels, in a real browser: every refusal a person can type names the field by
the label on the page (never the dataclass field behind it), and every field is found by its label, as a
screen reader names it (``get_by_label``, ``get_by_role("textbox", name=...)``)."""

from __future__ import annotations

import pytest

from tests.helpers import dashboard_page, field, says, shows, small_dashboard, type_into

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def opened(browser):
    """A small dashboard and one page on it, for the whole module."""
    with small_dashboard() as app, dashboard_page(browser, app.url, timeout_ms=90_000) as page:
        yield app, page


@pytest.fixture
def app(opened):
    return opened[0]


@pytest.fixture
def page(opened):
    return opened[1]


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name, exact=True).click()


def message_of(app, tab: str):
    panel = app.panel
    return {
        "Run": lambda: panel.run.message.content,
        "Learning": lambda: panel.learning.message.content,
        "UAV": lambda: panel.uav.message.content,
        "Limbic vs central": lambda: panel.results.trade_off.message.content,
    }[tab]


REFUSALS = [
    # (tab, label, typed, what the page says, the code name it must not say)
    ("Learning", "LR_NOP", "10", "LR_NOP must be in [1e-06, 1], got 10", "learning_rate"),
    ("Learning", "γ CHP", "2", "γ CHP must be in [0, 1], got 2", "gamma"),
    ("Learning", "Batch size NOP", "2.5", "Batch size NOP must be an integer, got '2.5'", "batch_size"),
    ("UAV", "Mass m (kg)", "-1", "Mass m (kg) must be a finite number > 0, got -1", "mass_kg"),
    ("UAV", "Propellers n_p", "2.5", "Propellers n_p must be an integer, got '2.5'", "num_propellers"),
    (
        "UAV",
        "Speed v_UAV (m/s)",
        "25",
        "Speed v_UAV (m/s) must be <= v_max (m/s) (20.0), got 25",
        "speed_mps",
    ),
    (
        "UAV",
        "Data per cluster (Mbit)",
        "-1",
        "Data per cluster (Mbit) must be a finite number >= 0, got -1",  # what was typed, not in bits
        "data_volume_bits",
    ),
    (
        "UAV",
        "Flight height h (m)",
        "20000",
        "Flight height h (m) must be a number in [0, 10000], got 20000",
        "flight",
    ),
    ("Run", "NOP epoch budget", "0", "NOP epoch budget must be an integer >= 1, got 0", "nop_epochs"),
    (
        "Limbic vs central",
        "Sensor weight W",
        "-1",
        "Sensor weight W must be a finite number >= 0",
        "sensor_weight",
    ),
    ("Limbic vs central", "Radio range (m, 0 = none)", "10", "Radio range 10 m leaves", "radio_range_m"),
]


@pytest.mark.parametrize(("tab", "label", "typed", "says_", "code"), REFUSALS, ids=[r[1] for r in REFUSALS])
def test_a_refusal_names_the_field_by_its_label(app, page, tab, label, typed, says_, code):
    if tab != "Limbic vs central":
        open_tab(page, tab)
    shown = field(page, label).input_value()
    message = message_of(app, tab)
    type_into(page, label, typed)
    says(page, message, says_)
    assert code not in message(), message()
    shows(page, label, shown)  # refused: the value in force again


def test_new_scenario_names_the_fields_it_refuses_by_their_labels(app, page):
    open_tab(page, "Scenario")
    type_into(page, "Clusters K", "300", then="Tab")
    page.get_by_role("button", name="New scenario").click()
    says(page, lambda: app.panel.scenario.message.content, "Sensors must be >= Clusters K (300), got 200")
    assert "num_" not in app.panel.scenario.message.content
    shows(page, "Clusters K", "20")


def typed_fields(app) -> dict[str, dict]:
    """Each control tab's typed fields (the Limbic vs central panel's too), by their labels."""
    panel = app.panel
    return {
        "Run": panel.run.group.fields,
        "Learning": panel.learning.group.fields,
        "UAV": panel.uav.group.fields,
        "Scenario": panel.scenario.group.fields,
        "Limbic vs central": panel.results.trade_off.fields,
    }


def test_every_typed_field_is_found_by_its_label(app, page):
    for tab, fields in typed_fields(app).items():
        if tab != "Limbic vs central":
            open_tab(page, tab)
        for f in fields.values():
            box = page.get_by_label(f.label, exact=True)
            box.first.wait_for(state="attached", timeout=20_000)
            assert box.count() == 1, (tab, f.label)
            assert box.evaluate("e => e.tagName") == "TEXTAREA", (tab, f.label)
            assert box.input_value() == f.text.value, (tab, f.label)
            assert page.get_by_role("textbox", name=f.label, exact=True).count() == 1, (tab, f.label)
    # what a screen reader's user (or a test) finds by the label is the field itself: typing there applies
    open_tab(page, "UAV")
    box = page.get_by_label("Speed v_UAV (m/s)", exact=True)
    box.click()
    page.keyboard.press("Control+A")
    page.keyboard.type("12", delay=80)
    page.keyboard.press("Enter")
    says(page, lambda: app.panel.uav.message.content, "Speed v_UAV (m/s) = 12 applied")
    type_into(page, "Speed v_UAV (m/s)", "10")
    says(page, lambda: app.panel.uav.message.content, "Speed v_UAV (m/s) = 10 applied")
