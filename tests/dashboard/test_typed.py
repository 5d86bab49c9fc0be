"""Numbers as typed: parsed exactly (scientific notation too) or refused in one line naming the field."""

from __future__ import annotations

import pytest

from dashboard.typed import in_labels, parse_number, show_number


@pytest.mark.parametrize(
    ("text", "value"),
    [("4e-5", 4e-5), ("0.004", 0.004), (" 30 ", 30.0), ("1E3", 1000.0), ("-1", -1.0), ("0.00004", 4e-5)],
)
def test_numbers_are_read_exactly_as_typed(text, value):
    assert parse_number(text, "x") == value


@pytest.mark.parametrize("text", ["abc", "", "  ", "1e", "-", "nan", "inf", "1_000", "0x10", "3,5"])
def test_what_is_not_a_number_is_refused_naming_the_field(text):
    with pytest.raises(ValueError, match=r"^speed_mps must be a number, got "):
        parse_number(text, "speed_mps")


def test_integers_are_never_rounded():
    assert parse_number("4", "num_propellers", integer=True) == 4
    assert parse_number("1e3", "rounds", integer=True) == 1000
    assert isinstance(parse_number("4.0", "n", integer=True), int)
    with pytest.raises(ValueError, match=r"num_propellers must be an integer, got '2.5'"):
        parse_number("2.5", "num_propellers", integer=True)


def test_values_in_force_are_shown_so_that_they_read_back_the_same():
    for value in (1.000027, 4e-5, 0.3, 10.0, 2, 1e6, 0.1 + 0.2):
        assert parse_number(show_number(value), "x") == pytest.approx(value, rel=1e-12)
    assert show_number(4) == "4" and show_number(10.0) == "10" and show_number(1.000027) == "1.000027"


def test_a_refusal_names_the_field_by_its_label():
    labels = {"speed_mps": "Speed v_UAV (m/s)", "max_speed_mps": "v_max (m/s)", "mass_kg": "Mass m (kg)"}
    message = "speed_mps must be <= max_speed_mps (20.0), got 25.0"
    assert in_labels(message, labels) == "Speed v_UAV (m/s) must be <= v_max (m/s) (20.0), got 25.0"
    # the field's own refusal ends with the text as typed (a field shown in Mbit is not refused in bits)
    refusal = "data_volume_bits must be a finite number >= 0, got -1000000.0"
    shown = in_labels(refusal, {"data_volume_bits": "Data (Mbit)"}, own="data_volume_bits", typed="-1")
    assert shown == "Data (Mbit) must be a finite number >= 0, got -1"
    assert in_labels("max_speed_mps = 30", {"speed_mps": "Speed"}) == "max_speed_mps = 30"  # whole names only
    assert in_labels("gamma does not apply", {}) == "gamma does not apply"
