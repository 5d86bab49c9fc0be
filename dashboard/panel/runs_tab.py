"""The Runs tab: the recorded runs, newest first, resuming one from its last checkpoint, and comparing 2-4
of them (their best energy per epoch in one chart, their best routes side by side, the settings that
differ: ``core.runs.compare``, drawn by ``dashboard.run_comparison``)."""

from __future__ import annotations

import threading
import time

import viser

from core.runs.catalogue import RunInfo
from core.runs.compare import MAX_RUNS, MIN_RUNS, ComparedRun, differing_settings, load_runs
from core.runs.recorder import RunError
from dashboard.panel.controller import Controller, PanelConfig
from dashboard.panel.widgets import Feedback
from dashboard.run_comparison import (
    differences_markdown,
    energy_overlay_aspect,
    energy_overlay_figure,
    routes_aspect,
    routes_figure,
)
from dashboard.texts import NO_RUNS, NO_SELECTION, runs_markdown

LISTED_RUNS = 10
"""The runs the tab lists (``DashboardApp.runs``), each with its "compare" checkbox."""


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
        self._add_compare(gui, root is not None)

    # ------------------------------------------------------------------ compare runs

    def _add_compare(self, gui: viser.GuiApi, recording: bool) -> None:
        """The "Compare runs" folder: a checkbox per listed run (made now, so that a watching page shows
        them read-only; each is tied to one run while that run is listed), Compare, and what it draws."""
        with gui.add_folder("Compare runs", visible=recording):
            gui.add_markdown(
                f"Tick {MIN_RUNS} to {MAX_RUNS} runs, then **Compare**: their best energy per epoch in one "
                "chart, their best routes side by side and the settings that differ."
            )
            self.compare_boxes: list[viser.GuiCheckboxHandle] = [
                gui.add_checkbox(f"run {i + 1}", False, visible=False) for i in range(LISTED_RUNS)
            ]
            self._box_orders = sorted(box.order for box in self.compare_boxes)
            self._box_runs: list[str | None] = [None] * LISTED_RUNS
            """The run each checkbox stands for (None: unused, hidden)."""
            self.compare_button: viser.GuiButtonHandle = gui.add_button("Compare", icon=viser.Icon.CHART_LINE)
            self.compare_button.on_click(self._on_compare)
            self.compare_message: viser.GuiMarkdownHandle = gui.add_markdown("")
            self.compare_energy: viser.GuiPlotlyHandle = gui.add_plotly(
                energy_overlay_figure(None), aspect=energy_overlay_aspect(None), visible=False
            )
            self.compare_routes: viser.GuiPlotlyHandle = gui.add_plotly(
                routes_figure(None), aspect=routes_aspect(None), visible=False
            )
            self.compare_settings: viser.GuiMarkdownHandle = gui.add_markdown("")
        self.compared: list[ComparedRun] | None = None
        """The runs the figures show (None: none compared yet)."""
        self._shown: dict[str, str] = {}
        """The figures' JSON as last sent (a Compare that changes nothing re-sends nothing)."""

    def chosen_runs(self) -> list[str]:
        """The names of the runs ticked for comparison, in the listing's order (newest first)."""
        with self._lock:
            ticked = {name for name, box in zip(self._box_runs, self.compare_boxes) if name and box.value}
            return [name for name in self._runs if name in ticked]

    def _on_compare(self, event: viser.GuiEvent) -> None:
        names = self.chosen_runs()
        with self._lock:
            paths = [self._runs[name].path for name in names if name in self._runs]
        try:
            runs = load_runs(paths)
        except RunError as e:
            self.feedback.report(self.compare_message, str(e), event)
            return
        self.show_comparison(runs)
        self.compare_message.content = (
            f"Comparing {len(runs)} runs as recorded at {time.strftime('%H:%M:%S')} (Compare again for "
            "newer epochs)."
        )

    def show_comparison(self, runs: list[ComparedRun]) -> None:
        """Draw ``runs`` (``core.runs.compare.load_runs``): the energy overlay, the route maps and the table
        of differing settings; a figure whose content has not changed is not sent again."""
        self.compared = runs
        for key, handle, figure, aspect in (
            ("energy", self.compare_energy, energy_overlay_figure(runs), energy_overlay_aspect(runs)),
            ("routes", self.compare_routes, routes_figure(runs), routes_aspect(runs)),
        ):
            text = figure.to_json()
            if self._shown.get(key) != text:
                self._shown[key] = text
                if handle.aspect != aspect:
                    handle.aspect = aspect
                handle.figure = figure
            if not handle.visible:
                handle.visible = True
        table = differences_markdown(runs, differing_settings(runs))
        if table != self.compare_settings.content:
            self.compare_settings.content = table

    def _show_boxes(self, runs: list[RunInfo]) -> None:
        """Tie a checkbox to each listed run: a run keeps its checkbox (and its tick) while it is listed, a
        new run takes a free one (unticked); the boxes are ordered as the listing (newest first)."""
        names = [r.name for r in runs[:LISTED_RUNS]]
        for i, name in enumerate(self._box_runs):
            if name is not None and name not in names:
                self._box_runs[i] = None
                if self.compare_boxes[i].value:
                    self.compare_boxes[i].value = False
        for name in names:
            if name not in self._box_runs:
                free = self._box_runs.index(None)
                self._box_runs[free] = name
                if self.compare_boxes[free].value:
                    self.compare_boxes[free].value = False
        rank = {name: i for i, name in enumerate(names)}
        by_name = {r.name: r for r in runs}
        for i, (box, name) in enumerate(zip(self.compare_boxes, self._box_runs)):
            visible = name is not None
            if visible:
                info = by_name[name]
                label, hint = name, f"{info.status}, {info.epochs} epochs"
                order = self._box_orders[rank[name]]
            else:
                label, hint, order = f"run {i + 1}", None, self._box_orders[i]
            if box.label != label:
                box.label = label
            if box.hint != hint:
                box.hint = hint
            if box.order != order:
                box.order = order
            if box.visible != visible:
                box.visible = visible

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
            self._show_boxes(runs)
        self._enable_resume()
