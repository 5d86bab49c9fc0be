""" "Show in the scene (this tab)": whether one browser tab's scene draws the game's route, the central-sink
route or both (first in the shared "Limbic vs central" tab)."""

from __future__ import annotations

import viser

from dashboard.tab_texts import SHOW_CHOICES
from dashboard.tab_view.view_settings import ViewSettings


class SceneChoice:
    """The dropdown (in ``client.gui``); a choice ticks the View tab's two route boxes to match.

    Args:
        gui: the tab's own GUI (``client.gui``), inside the shared "Limbic vs central" tab.
        settings: the tab's view settings (the choice sets two of them).
    """

    def __init__(self, gui: viser.GuiApi, settings: ViewSettings) -> None:
        self.settings = settings
        self.choice: viser.GuiDropdownHandle[str] = gui.add_dropdown(
            "Show in the scene (this tab)", tuple(SHOW_CHOICES), initial_value="Game", order=-100.0
        )
        self.choice.on_update(self._on_choice)
        settings.on_restore.append(self._restore)

    def _on_choice(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # "Restore view defaults" set it
            return
        self.settings.show_routes(*SHOW_CHOICES[str(self.choice.value)])

    def _restore(self) -> None:
        self.choice.value = "Game"
