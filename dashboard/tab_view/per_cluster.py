"""The "Per cluster" tab of one browser tab: which sinks moved and what each saved, sorted as the tab
chose (the breakdown itself is shared: ``SideBySide.breakdown``)."""

from __future__ import annotations

import viser

from core.game.compare import Breakdown
from core.game.events import Snapshot
from dashboard.tab_texts import SORTS, breakdown_markdown
from dashboard.tab_view.view_settings import ViewSettings


class PerCluster:
    """The sort choice and the per-cluster table (in ``client.gui``).

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared Per cluster tab.
        settings: the tab's view settings (the sort is one of them; "Restore view defaults" resets it).
    """

    def __init__(self, gui: viser.GuiApi, settings: ViewSettings) -> None:
        self.settings = settings
        self._key: tuple | None = None
        sort = settings.options.sort
        self.sort: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Sort by", tuple(SORTS), initial_value=sort
        )
        self.table: viser.GuiMarkdownHandle = gui.add_markdown(breakdown_markdown(None, sort))
        self.sort.on_update(lambda e: settings.set_option(e, sort=str(e.target.value)))
        settings.on_restore.append(self._restore)

    def _restore(self) -> None:
        self.sort.value = self.settings.options.sort

    def refresh(self, snap: Snapshot, breakdown: Breakdown | None) -> None:
        """Redraw the table when the breakdown or the sort changed."""
        sort = self.settings.options.sort
        key = (id(breakdown), sort)
        if key != self._key:
            self._key = key
            self.table.content = breakdown_markdown(breakdown, sort, snap.scenario.distance == "euclidean")
