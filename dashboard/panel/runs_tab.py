"""The Runs tab: the recorded runs, newest first, and resuming one from its last checkpoint."""

from __future__ import annotations

import threading

import viser

from core.runs.catalogue import RunInfo
from dashboard.panel.controller import Controller, PanelConfig
from dashboard.panel.widgets import Feedback
from dashboard.texts import NO_RUNS, NO_SELECTION, runs_markdown


class RunsTab:
    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback, config: PanelConfig) -> None:
        self.app, self.feedback = app, feedback
        self._runs: dict[str, RunInfo] = {}
        self._lock = threading.RLock()  # setting the options runs _enable_resume
        root = config.runs_root
        self.table: viser.GuiMarkdownHandle = gui.add_markdown(
            "No runs recorded yet." if root is not None else "Recording is off (`--no-record`)."
        )
        self.run_choice: viser.GuiDropdownHandle[str] = gui.add_dropdown("Run", (NO_RUNS,))
        self.run_choice.on_update(lambda e: self._enable_resume())
        self.resume_selected: viser.GuiButtonHandle = gui.add_button(
            "Resume selected", icon=viser.Icon.PLAYER_PLAY, disabled=True
        )
        self.resume_selected.on_click(self._on_resume_selected)
        self.refresh_button: viser.GuiButtonHandle = gui.add_button("Refresh", icon=viser.Icon.REFRESH)
        self.refresh_button.on_click(lambda e: self.refresh(app.runs()))
        gui.add_markdown(
            f"Every game is recorded under `{root}`; a stopped, failed or interrupted run resumes from "
            "its last checkpoint (the current game stops)."
            if root is not None
            else "Start `run_dashboard.py` without `--no-record` to record runs and resume them."
        )
        self.message: viser.GuiMarkdownHandle = gui.add_markdown("")

    def _on_resume_selected(self, event: viser.GuiEvent) -> None:
        with self._lock:
            info = self._runs.get(self.run_choice.value)
        if info is None:
            self.feedback.report(self.message, "no run selected", event)
            return
        try:
            self.app.resume_run(info.path)
        except (ValueError, OSError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.message.content = f"Resuming **{info.name}** from epoch {info.checkpoint_epoch}."

    def _enable_resume(self) -> None:
        with self._lock:
            info = self._runs.get(self.run_choice.value)
        disabled = info is None or not info.resumable
        if self.resume_selected.disabled != disabled:
            self.resume_selected.disabled = disabled

    def refresh(self, runs: list[RunInfo]) -> None:
        """Show ``runs`` (``list_runs``) in the table and the dropdown; keep the selection if it is listed.

        A selected run that is no longer listed (its folder was removed, or newer runs pushed it off the
        list) is not swapped for another run: the dropdown shows ``NO_SELECTION`` (Resume disabled) until
        the user picks one, so a click on Resume never resumes a run the user did not choose.
        """
        with self._lock:
            selected = self.run_choice.value
            gone = selected in self._runs and all(r.name != selected for r in runs)
            if gone and self._runs[selected].path.is_dir():
                why = f"no longer listed (the list shows the {len(runs)} most recent readable runs)"
            else:
                why = "no longer in the runs folder"
            self._runs = {r.name: r for r in runs}
            text = runs_markdown(runs)
            if text != self.table.content:
                self.table.content = text
            options = tuple(self._runs) or (NO_RUNS,)
            if self._runs and (gone or selected == NO_SELECTION):
                options = (NO_SELECTION, *options)
            if options != tuple(self.run_choice.options):
                self.run_choice.options = options  # viser selects options[0] if the value is not listed
            if gone:
                self.feedback.report(self.message, f"{selected} is {why}")
        self._enable_resume()
