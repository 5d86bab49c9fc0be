"""What a view of the scene draws: the shared scene's settings (``DashboardApp.view``) and each browser
tab's own (``dashboard.tab_view.ViewSettings``) are one frozen dataclass, replaced as a whole.

Nothing here imports viser, so the per-tab rules (``dashboard.tab_texts``) are tested without a server.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ViewOptions:
    """What a view draws (replaced as a whole by GUI callbacks; read by the drawing loop)."""

    show_game_route: bool = True
    show_central_route: bool = False
    show_hulls: bool = True
    show_labels: bool = True
    show_legend: bool = True
    """The legend over the scene (under the headline)."""
    show_uav: bool = True
    fly_uav: bool = False
    """The UAV model flies along the route (True) or waits at its start (False: nothing moves between route
    changes, so a browser without a GPU draws no frames in between)."""
    chp_preference: bool = False
    """Colour every sink candidate by its chooser's Q-value for choosing it, scaled within its cluster
    (``dashboard.preference``)."""
    route: str = "best"
    """"best" (the best route found so far: the one the comparison, the ledger and the exports use),
    "current" (the partners' greedy route now), or "best + current": a tab's "Route drawn", the best route
    with the current one drawn thin over it (``draws_current``)."""
    sort: str = "energy saved"
    """The per-cluster table's order (a key of ``dashboard.tab_texts.SORTS``)."""
    animation_speed: float = 100.0
    """The UAV model flies this many times faster than the real cruise speed v_UAV."""
    vertical_exaggeration: float = 3.0
    """Heights are drawn this many times taller than the plan's scale."""

    @property
    def draws_current(self) -> bool:
        """The partners' current route is drawn too, thin, over the best route so far."""
        return self.route == "best + current"

    @property
    def own_live_layer(self) -> bool:
        """True when these heights or this animation differ from the shared scene's: a tab then draws its
        own copy of the live layer and hides the shared one (``dashboard.tab_view.own_live_layer``)."""
        d = ViewOptions()
        return (
            self.animation_speed != d.animation_speed or self.vertical_exaggeration != d.vertical_exaggeration
        )


__all__ = ["ViewOptions"]
