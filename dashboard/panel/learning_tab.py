"""The Learning tab: each partner's LR (slider and exact field), ε growth, γ, batch size, target update."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import viser

from core.algorithms import algorithm
from core.game.events import SetAgentParam, SetEpsilonGrowth, SetLearningRate
from core.model.params import AgentParams
from dashboard.panel.controller import Controller
from dashboard.panel.fields import FieldGroup, TypedField
from dashboard.panel.widgets import Feedback
from dashboard.texts import format_rate
from dashboard.typed import in_labels, show_number

LR_MIN, LR_MAX = 1e-6, 1.0
"""The learning rates the field and the slider both take (the slider is log10, so the same range)."""
LR_LOG_MIN, LR_LOG_MAX = math.log10(LR_MIN), math.log10(LR_MAX)
PARTNERS = ("CHP", "NOP")
DQN_ONLY = ("gamma", "batch_size", "target_update_interval")
"""Fields the attention NOP has no use for (it learns on-policy: no replay, no target network)."""
ATTENTION_NOTE = (
    "**Attention NOP** (G-F Attention): LR is the Adam step of its per-instance fine-tuning (EAS); "
    "ε decay is how fast its sampling temperature cools within a phase. γ, batch size and target "
    "update do not apply to it (no replay, no target network) and are disabled."
)


def agent_labels(partner: str) -> dict[str, str]:
    """The labels of one partner's typed fields, by the AgentParams field each sets."""
    return {
        "learning_rate": f"LR_{partner}",
        "epsilon_growth": f"ε decay (growth) {partner}",
        "gamma": f"γ {partner}",
        "batch_size": f"Batch size {partner}",
        "target_update_interval": f"Target update {partner}",
    }


class AgentControls:
    """One partner's folder: the LR slider (log10) and typed field kept in step, and the other numbers."""

    def __init__(
        self, gui: viser.GuiApi, app: Controller, feedback: Feedback, partner: str, group: FieldGroup
    ) -> None:
        self.app, self.feedback, self.partner, self.group = app, feedback, partner, group
        params = self.settings()
        marks = tuple((math.log10(v), f"{v:g}") for v in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0))
        self.lr_slider: viser.GuiSliderHandle[float] = gui.add_slider(
            f"log10 LR_{partner}",
            min=LR_LOG_MIN,
            max=LR_LOG_MAX,
            step=0.01,
            initial_value=round(math.log10(params.learning_rate), 2),
            marks=marks,
        )
        self.lr_slider.on_update(feedback.guarded(self._on_lr_slider))
        self.labels = agent_labels(partner)
        """The AgentParams fields this folder sets, and their labels (a refusal names the label)."""

        def add(code: str, value, apply, **kwargs) -> TypedField:
            label = self.labels[code]
            return group.add(
                gui, f"{code} ({partner})", label, value, apply, code=code, labels=self.labels, **kwargs
            )

        self.lr: TypedField[float] = add(
            "learning_rate", float(params.learning_rate), self._apply_lr, show=format_rate
        )
        self.eps_growth: TypedField[float] = add(
            "epsilon_growth", float(params.epsilon_growth), self._apply_eps
        )
        self.gamma: TypedField[float] = add(
            "gamma", float(params.gamma), lambda v: self._apply_agent_param("gamma", v)
        )
        self.batch: TypedField[int] = add(
            "batch_size",
            int(params.batch_size),
            lambda v: self._apply_agent_param("batch_size", v),
            integer=True,
        )
        self.target_interval: TypedField[int] = add(
            "target_update_interval",
            int(params.target_update_interval),
            lambda v: self._apply_agent_param("target_update_interval", v),
            integer=True,
        )

        self.note: viser.GuiMarkdownHandle | None = (
            gui.add_markdown(ATTENTION_NOTE, visible=False) if partner == "NOP" else None
        )
        self.show_algorithm(app.settings.algo)

    def settings(self) -> AgentParams:
        s = self.app.settings
        current = s.chp if self.partner == "CHP" else s.nop
        if current is None:
            spec = algorithm(s.algo)
            current = spec.chp_defaults() if self.partner == "CHP" else spec.nop_defaults()
        return current

    @property
    def attention(self) -> bool:
        """This folder drives the attention NOP (of the algorithm in the settings)."""
        return self.partner == "NOP" and algorithm(self.app.settings.algo).nop == "attention"

    def show_algorithm(self, algo: str) -> None:
        """Disable the DQN-only fields (and explain the others) when ``algo``'s NOP is the attention one."""
        off = self.partner == "NOP" and algorithm(algo).nop == "attention"
        for field in (self.gamma, self.batch, self.target_interval):
            field.text.disabled = off
        if self.note is not None:
            self.note.visible = off

    def show_lr(self, value: float) -> None:
        """Show ``value`` in the field and the slider without applying it."""
        self.lr.show(float(value))
        self._show_slider(value)

    def _show_slider(self, value: float) -> None:
        self.feedback.set_quietly(
            self.lr_slider, float(np.clip(round(math.log10(value), 2), LR_LOG_MIN, LR_LOG_MAX))
        )

    def _replace(self, **changes: object) -> AgentParams:
        """This partner's settings with ``changes`` (the dataclass validates and names the field; the
        typed field puts its label, which names the partner, in the message)."""
        return dataclasses.replace(self.settings(), **changes)

    def _apply_lr(self, value: float) -> str:
        partner = self.partner
        if not (LR_MIN <= value <= LR_MAX):
            raise ValueError(f"learning_rate must be in [{LR_MIN:g}, {LR_MAX:g}], got {value!r}")
        params = self._replace(learning_rate=float(value))
        self.app.update_settings(**{partner.lower(): params})
        self.app.post(SetLearningRate(partner, params.learning_rate))
        self._show_slider(params.learning_rate)
        return f"LR_{partner} = {format_rate(params.learning_rate)} applied."

    def _on_lr_slider(self, event: viser.GuiEvent) -> None:
        value = float(f"{10.0 ** float(self.lr_slider.value):.2g}")
        try:
            message = self._apply_lr(value)
        except ValueError as e:
            self.feedback.report(self.group.message, in_labels(str(e), self.labels), event)  # type: ignore[arg-type]
            return
        self.lr.show(value)
        if self.group.message is not None:
            self.group.message.content = message

    def _apply_eps(self, value: float) -> str:
        params = self._replace(epsilon_growth=float(value))
        self.app.update_settings(**{self.partner.lower(): params})
        self.app.post(SetEpsilonGrowth(self.partner, params.epsilon_growth))
        return f"ε decay {self.partner} = {show_number(params.epsilon_growth)} applied."

    def _apply_agent_param(self, name: str, value: float | int) -> str:
        if self.attention:
            raise ValueError(f"{name} does not apply to the attention NOP (no replay, no target network)")
        params = self._replace(**{name: value})
        self.app.update_settings(**{self.partner.lower(): params})
        self.app.post(SetAgentParam(self.partner, name, value))
        return f"{self.labels[name]} = {show_number(value)} applied."


class LearningTab:
    """Both partners' folders; LR and ε growth apply to the running training at once."""

    def __init__(self, gui: viser.GuiApi, app: Controller, feedback: Feedback) -> None:
        self.group = FieldGroup(feedback)
        self.agents: dict[str, AgentControls] = {}
        folders = [
            gui.add_folder(f"{partner} ({'cluster heads' if partner == 'CHP' else 'visiting order'})")
            for partner in PARTNERS
        ]
        gui.add_markdown(
            "LR and ε decay apply to the running training at once; the slider is log10(LR), "
            "the field takes exact values (Table 1: 0.001, 0.004, 0.01, 0.0004, 0.00004 or 4e-5 ...). "
            "A typed value applies on Enter (or Apply)."
        )
        self.group.add_lines(gui)
        for partner, folder in zip(PARTNERS, folders):
            with folder:
                self.agents[partner] = AgentControls(gui, app, feedback, partner, self.group)
        self.app = app
        self.defaults: viser.GuiButtonHandle = gui.add_button(
            "Restore Table 1 defaults", icon=viser.Icon.REFRESH, hint="Both partners, for the algorithm"
        )
        self.defaults.on_click(lambda e: self.restore_defaults())

    def show_agents(self) -> None:
        """Show both partners' settings (the algorithm changed them) and which fields apply to its NOP."""
        for agent in self.agents.values():
            params = agent.settings()
            agent.show_algorithm(self.app.settings.algo)
            agent.show_lr(params.learning_rate)
            agent.eps_growth.show(float(params.epsilon_growth))
            agent.gamma.show(float(params.gamma))
            agent.batch.show(int(params.batch_size))
            agent.target_interval.show(int(params.target_update_interval))

    def restore_defaults(self) -> None:
        """Table 1's values for the algorithm, applied to the running training and shown in the fields."""
        spec = algorithm(self.app.settings.algo)
        for partner, params in (("CHP", spec.chp_defaults()), ("NOP", spec.nop_defaults())):
            agent = self.agents[partner]
            self.app.update_settings(**{partner.lower(): params})
            self.app.post(SetLearningRate(partner, params.learning_rate))
            self.app.post(SetEpsilonGrowth(partner, params.epsilon_growth))
            if not agent.attention:
                for name in DQN_ONLY:
                    self.app.post(SetAgentParam(partner, name, getattr(params, name)))
            agent.show_lr(params.learning_rate)
            agent.eps_growth.show(float(params.epsilon_growth))
            agent.gamma.show(float(params.gamma))
            agent.batch.show(int(params.batch_size))
            agent.target_interval.show(int(params.target_update_interval))
        extra = "."
        if spec.chp_changes or spec.nop == "attention":
            batch = spec.chp_defaults().batch_size
            extra = f"; {spec.label}'s own: its NOP's fine-tuning, a CHP batch of {batch} (Model note 28)."
        self.message.content = (
            "Table 1 defaults restored for both partners (applied to the running training)" + extra
        )

    @property
    def message(self) -> viser.GuiMarkdownHandle:
        assert self.group.message is not None
        return self.group.message
