"""The replay timeline of a real game: phases, equilibria and routes at any epoch agree with the game."""

import numpy as np
import pytest

from core.game.events import Snapshot
from core.game.game import StackelbergGame
from core.game.timeline import Timeline
from core.model.params import GameParams
from tests.helpers import limbic_scenario


@pytest.fixture(scope="module")
def played():
    """A short default game (local search, plays on after equilibria), every snapshot kept."""
    s = limbic_scenario(seed=2)
    game = StackelbergGame(
        s, "gf-dueling", seed=0, game=GameParams(nop_epochs=320, rounds=4, chp_max_epochs=40, chp_patience=10)
    )
    timeline = Timeline()
    snaps: list[Snapshot] = []
    game.subscribe(timeline.observe)
    game.subscribe(snaps.append)
    timeline.observe(game.snapshot())  # epoch 0, as the dashboard stores it before the first epoch
    result = game.run()
    return game, result, timeline, snaps


def test_the_end_of_the_timeline_is_the_game_result(played):
    game, result, timeline, _ = played
    assert timeline.first_epoch == 0
    assert timeline.last_epoch == result.epochs
    end = timeline.at(result.epochs)
    assert np.array_equal(end.best.heads, result.heads) and np.array_equal(end.best.order, result.order)
    assert end.best.tour_length == pytest.approx(result.tour_length)
    assert end.equilibria == result.equilibria
    assert timeline.at(10**9).epoch == result.epochs  # clamped


def test_epoch_zero_is_the_starting_route(played):
    game, _, timeline, _ = played
    start = timeline.at(0)
    s = game.scenario
    assert start.round is None and start.partner is None and start.equilibria == 0
    assert np.array_equal(start.best.heads, s.central_nodes)  # the CHP starts from the central nodes
    assert start.best.tour_length == pytest.approx(s.tour_length(start.best.heads, start.best.order))


def test_every_point_matches_the_snapshot_published_at_that_epoch(played):
    game, _, timeline, snaps = played
    s = game.scenario
    last_of_epoch = {snap.epoch: snap for snap in snaps}  # the newest snapshot of each epoch
    for epoch, snap in last_of_epoch.items():
        point = timeline.at(epoch)
        assert np.array_equal(point.best.heads, snap.best_heads)
        assert np.array_equal(point.best.order, snap.best_order)
        assert np.array_equal(point.current.heads, snap.heads)
        assert np.array_equal(point.current.order, snap.order)
        assert point.best.tour_length == pytest.approx(s.tour_length(snap.best_heads, snap.best_order))
        assert point.equilibria == snap.equilibria
    # between two snapshots (a NOP batch) the route is the one of the batch's start
    lengths = [timeline.at(e).best.tour_length for e in range(timeline.last_epoch + 1)]
    assert all(b <= a + 1e-9 for a, b in zip(lengths, lengths[1:]))  # the best never gets worse


def test_rounds_and_partners_come_from_the_history(played):
    _, result, timeline, _ = played
    h = result.history
    for epoch in range(1, result.epochs + 1):
        point = timeline.at(epoch)
        assert point.round == int(h.column("round")[epoch - 1])
        assert point.partner == ("CHP", "NOP")[int(h.column("partner")[epoch - 1])]
        assert point.epoch_tour_length == pytest.approx(h.column("tour_length")[epoch - 1])


def test_phases_cover_the_game_in_turns_and_equilibria_fall_on_round_ends(played):
    _, result, timeline, _ = played
    phases = timeline.phases()
    assert phases[0].first == 1 and phases[-1].last == result.epochs
    assert all(b.first == a.last + 1 for a, b in zip(phases, phases[1:]))
    assert [p.partner for p in phases] == ["CHP", "NOP"] * (len(phases) // 2)
    assert [p.round for p in phases] == sorted(p.round for p in phases)
    assert result.equilibria >= 1  # this game reaches one (and plays on)
    ends = {p.last for p in phases if p.partner == "NOP"}
    eq = timeline.equilibrium_epochs()
    assert len(eq) == result.equilibria
    assert set(eq) <= ends
    for e in eq:
        assert timeline.at(e).equilibria > timeline.at(e - 1).equilibria
    best = timeline.best_improvements()
    assert best[0] == 0 and best == sorted(best)


def test_a_timeline_started_late_knows_no_earlier_route(played):
    game, _, _, snaps = played
    late = Timeline()
    for snap in snaps[len(snaps) // 2 :]:
        late.observe(snap)
    first = late.first_epoch
    assert first == snaps[len(snaps) // 2].epoch
    assert late.at(first - 1).best is None
    assert late.at(first - 1).round is not None  # the history still says which phase it was
    assert late.at(first).best is not None
    with pytest.raises(ValueError, match="after epoch"):
        late.observe(snaps[0])
