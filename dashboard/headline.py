"""The headline over the scene: what the game's sinks save the UAV and cost the sensors (pure: no viser).

One sentence from the limbic-vs-central ledger (``core.routing.ledger``): the UAV energy the game's best
route saves against the central-sink route, how many times the sensors' radio energy per collection round
the game's sinks make them pay, and the network lifetime with the central nodes and with the game's sinks.
The top panel (``dashboard.panel.results``) shows it in every page, whatever tab is open.
"""

from __future__ import annotations

from core.routing.ledger import Ledger
from dashboard.texts import format_energy

WAITING = "computing…"
"""What the headline says until the central-sink route (and so the ledger) is known."""


def sensors_ratio_text(book: Ledger) -> str:
    """'pay 4.3 × more', 'pay 2.0 × less' or 'pay about as much' radio energy per collection round."""
    central, game = book.central.sensor_j, book.game.sensor_j
    if central <= 0 or game <= 0:
        return "pay " + ("no more" if game <= central else "more")
    ratio = game / central
    if 0.95 <= ratio <= 1.05:
        return "pay about as much"
    return f"pay {ratio:.1f} × more" if ratio > 1 else f"pay {1 / ratio:.1f} × less"


def headline_markdown(book: Ledger | None, waiting: str = WAITING) -> str:
    """The headline: "The game's sinks save X kJ (Y %) of UAV energy against the central nodes; the sensors
    pay Z × more radio energy per collection round; lifetime A → B collection rounds" (``waiting`` until
    the ledger is known)."""
    if book is None:
        return f"**The game's sinks against the central nodes:** {waiting}"
    saved = book.uav_saved_j
    uav = (
        f"save **{format_energy(saved)} ({book.uav_saved_percent:.1f} %)** of UAV energy"
        if saved >= 0
        else f"cost **{format_energy(-saved)} ({-book.uav_saved_percent:.1f} %) more** UAV energy"
    )
    lifetime = f"**{book.central.lifetime_rounds:,} → {book.game.lifetime_rounds:,}** collection rounds"
    return (
        f"The game's sinks {uav} against the central nodes; the sensors "
        f"**{sensors_ratio_text(book)}** radio energy per collection round; lifetime {lifetime}."
    )


__all__ = ["WAITING", "headline_markdown", "sensors_ratio_text"]
