"""The legend lists what the scene draws now: conditional lines come and go with what they explain."""

from __future__ import annotations

from dashboard.tab_view.legend_view import ENTRIES, entries


def texts(**flags) -> list[str]:
    return [e.text for e in entries(False, **flags)]


def test_lines_for_what_is_not_drawn_are_left_out_and_come_back_when_it_is():
    everything = texts()
    assert everything == [e.text for e in ENTRIES]
    bare = texts(sites=False, replay=False, pick=False)
    for words in (
        "launch site (brown box)",
        "UAV driven between sites",
        "replayed route (Replay)",
        "route via picked sinks",
    ):
        assert words in everything and words not in bare
    assert len(bare) == len(everything) - 4
    assert "replayed route (Replay)" in texts(sites=False, replay=True, pick=False)
    air = texts(wind=True, no_fly=True, preference=True, sites=False, replay=False, pick=False)
    assert air[: len(bare)] == bare and len(air) == len(bare) + 3


def test_the_over_battery_line_follows_the_routes_line():
    lines = [e.text for e in entries(True, sites=False)]
    at = next(i for i, t in enumerate(lines) if t.startswith("best route"))
    assert lines[at + 1] == "sortie over the usable battery"
