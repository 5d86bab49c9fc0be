"""The Learning tab: each partner's LR (slider and exact field), ε growth, γ, batch size, target update."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import viser

from core.game.events import SetAgentParam, SetEpsilonGrowth, SetLearningRate
from core.model.params import AgentParams, chp_defaults, nop_defaults
from dashboard.panel.controller import Controller
from dashboard.panel.run_tab import as_int
from dashboard.panel.widgets import Feedback
from dashboard.texts import format_rate

LR_LOG_MIN, LR_LOG_MAX = -5.0, -1.0
PARTNERS = ("CHP", "NOP")


class AgentControls:
    """One partner's folder: the LR slider (log10) and field kept in step, and the other numbers."""

    def __init__(
        self,
        gui: viser.GuiApi,
        app: Controller,
        feedback: Feedback,
        partner: str,
        message: viser.GuiMarkdownHandle,
    ) -> None:
        self.app, self.feedback, self.partner, self.message = app, feedback, partner, message
        params = self.settings()
        marks = tuple((math.log10(v), f"{v:g}") for v in (1e-5, 1e-4, 1e-3, 1e-2, 1e-1))
        self.lr_slider: viser.GuiSliderHandle[float] = gui.add_slider(
            f"log10 LR_{partner}",
            min=LR_LOG_MIN,
            max=LR_LOG_MAX,
            step=0.01,
            initial_value=round(math.log10(params.learning_rate), 2),
            marks=marks,
        )
        self.lr_slider.on_update(feedback.guarded(self._on_lr_slider))
        self.lr: viser.GuiNumberHandle[float] = gui.add_number(
            f"LR_{partner}", float(params.learning_rate), step=1e-6, min=1e-6, max=1.0
        )
        self.lr.on_update(feedback.guarded(self._on_lr_number))
        self.eps_growth: viser.GuiNumberHandle[float] = gui.add_number(
            f"ε decay (growth) {partner}", float(params.epsilon_growth), step=1e-6, min=1.0, max=2.0
        )
        self.eps_growth.on_update(feedback.guarded(self._on_eps))
        self.gamma: viser.GuiNumberHandle[float] = gui.add_number(
            f"γ {partner}", float(params.gamma), step=0.01, min=0.0, max=1.0
        )
        self.batch: viser.GuiNumberHandle[int] = gui.add_number(
            f"Batch size {partner}", int(params.batch_size), step=1
        )
        self.target_interval: viser.GuiNumberHandle[int] = gui.add_number(
            f"Target update {partner}", int(params.target_update_interval), step=1
        )
        for name, handle in (
            ("gamma", self.gamma),
            ("batch_size", self.batch),
            ("target_update_interval", self.target_interval),
        ):
            handle.on_update(feedback.guarded(lambda e, n=name: self._on_agent_param(n, e)))

    def settings(self) -> AgentParams:
        s = self.app.settings
        current = s.chp if self.partner == "CHP" else s.nop
        if current is None:
            dueling = s.algo == "gf-dueling"
            current = chp_defaults(dueling) if self.partner == "CHP" else nop_defaults(dueling)
        return current

    def show_lr(self, value: float) -> None:
        """Show ``value`` in the field and the slider without applying it."""
        self.feedback.set_quietly(self.lr, float(value))
        self.feedback.set_quietly(self.lr_slider, round(math.log10(value), 2))

    def _apply_lr(self, value: float, event: viser.GuiEvent) -> bool:
        partner = self.partner
        try:
            params = dataclasses.replace(self.settings(), learning_rate=float(value))  # validates
            if not (1e-6 <= params.learning_rate <= 1.0):
                raise ValueError(f"learning_rate must be in [1e-06, 1], got {value!r}")
        except (ValueError, TypeError) as e:
            self.feedback.report(self.message, str(e), event)
            return False
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetLearningRate(partner, params.learning_rate))
        self.message.content = f"LR_{partner} = {format_rate(params.learning_rate)} applied."
        return True

    def _on_lr_slider(self, event: viser.GuiEvent) -> None:
        value = float(f"{10.0 ** float(self.lr_slider.value):.2g}")
        if self._apply_lr(value, event):
            self.feedback.set_quietly(self.lr, value)

    def _on_lr_number(self, event: viser.GuiEvent) -> None:
        value = float(self.lr.value)
        if self._apply_lr(value, event) and value > 0:
            self.feedback.set_quietly(
                self.lr_slider, float(np.clip(round(math.log10(value), 2), LR_LOG_MIN, LR_LOG_MAX))
            )

    def _on_eps(self, event: viser.GuiEvent) -> None:
        partner = self.partner
        try:
            params = dataclasses.replace(self.settings(), epsilon_growth=float(self.eps_growth.value))
        except (ValueError, TypeError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetEpsilonGrowth(partner, params.epsilon_growth))
        self.message.content = f"ε decay {partner} = {params.epsilon_growth:g} applied."

    def _on_agent_param(self, name: str, event: viser.GuiEvent) -> None:
        partner = self.partner
        raw = event.target.value
        try:
            value = float(raw) if name == "gamma" else as_int(raw, name)
            params = dataclasses.replace(self.settings(), **{name: value})
        except (ValueError, TypeError) as e:
            self.feedback.report(self.message, str(e), event)
            return
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetAgentParam(partner, name, value))
        self.message.content = f"{name} {partner} = {value:g} applied."


class LearningTab:
    """Both partners' folders; LR and ε growth apply to the running training at once."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback) -> None:
        self.agents: dict[str, AgentControls] = {}
        folders = []
        for partner in PARTNERS:
            folders.append(
                gui.add_folder(f"{partner} ({'cluster heads' if partner == 'CHP' else 'visiting order'})")
            )
        gui.add_markdown(
            "LR and ε decay apply to the running training at once; the slider is log10(LR), "
            "the field takes exact values (Table 1: 0.001, 0.004, 0.01, 0.0004, 0.00004 ...)."
        )
        self.message: viser.GuiMarkdownHandle = gui.add_markdown("")
        for partner, folder in zip(PARTNERS, folders):
            with folder:
                self.agents[partner] = AgentControls(gui, app, feedback, partner, self.message)
