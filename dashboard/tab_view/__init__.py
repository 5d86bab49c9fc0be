"""What each browser tab has to itself: its view settings, a replay of the game, sinks picked by hand, the
sort of the per-cluster table, and figure downloads; one class per sub-tab.

The shared scene (``dashboard.scene_view``) is drawn once for every tab. A ``TabView`` adds, for its own tab
only, ``client.gui`` widgets (placed inside the shared panels' tabs, which viser allows) and ``client.scene``
overlay nodes: the replayed route (purple) and the hand-picked route (orange). It also sets the visibility of
the shared nodes in its own tab (``dashboard.tab_texts.layer_visibility``), so a presenter's toggles never
change what the audience sees, and a tab that replays hides the live route. Nothing here changes the game:
a page without the control token (``dashboard.access``) can use all of it.

    manager.py          TabViews: one TabView per connected tab; the Side by side tab they share
    tab.py              TabView: one object per sub-tab, and the drawing loop's step for the tab
    view_settings.py    ViewSettings: the View tab's "This tab's view" (the tab's ``options``)
    scene_choice.py     SceneChoice: "Show in the scene (this tab)"
    downloads.py        Downloads: the figures sent to this tab
    replay.py           Replay: scrub or play the game back
    pick_a_sink.py      PickASink: sinks picked by clicking sensors, priced at once
    per_cluster.py      PerCluster: the per-cluster table, sorted as the tab chose
    side_by_side.py     SideBySide: the shared figure and breakdown
    front_view.py       FrontSweep (shared: the sweep of W, its figure), FrontPoints (the point a tab shows)
    own_live_layer.py   OwnLiveLayer: the tab's own copy of the live layer, and the current route
    preference_view.py  PreferenceView: the sink candidates coloured by the CHP's Q-values, in this tab
    node_visibility.py  SharedNodeVisibility: the shared nodes' visibility, sent to this tab alone
    overlays.py         what the overlay nodes share

The computations are the core's: ``core.game.timeline`` (the replay), ``core.game.compare`` (the hand-picked
route, the per-cluster breakdown); the drawing loop calls ``TabViews.refresh``.
"""

from dashboard.tab_view.manager import TabViews
from dashboard.tab_view.tab import TabView

__all__ = ["TabView", "TabViews"]
