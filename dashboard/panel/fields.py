"""Typed number fields: what a person types is applied exactly, once, when they commit it.

viser 1.1.1's number input sends every keystroke (typing ``30`` sends 3, then 30) and its Mantine widget
drops ``e`` (so ``4e-5`` cannot be typed) and clamps to min/max when the field is left. So each field here
is a text input in its own label-less form (``GuiApi.add_form``): keystrokes only change the *draft*, and
the browser submits the form on Enter, which commits that one field. A tab's "Apply typed values" button
commits every draft in it (for a person who Tabs from field to field). A commit parses the text
(``dashboard.typed``), lets the tab apply it (the core's dataclass validates), and either keeps it in force
or refuses it: the message names the field, the shown text goes back to the value in force, nothing changes.
While a draft differs from the value in force the tab says so ("typed, not applied yet"), so what a person
sees is never silently different from what runs.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

import viser

from dashboard.panel.widgets import Feedback
from dashboard.typed import parse_number, show_number

T = TypeVar("T", int, float)


class TypedField(Generic[T]):
    """One number: a text input in its own form, the value in force, and how to apply a new one."""

    def __init__(
        self,
        group: FieldGroup,
        gui: viser.GuiApi,
        name: str,
        label: str,
        value: T,
        apply: Callable[[T], str],
        *,
        integer: bool = False,
        show: Callable[[T], str] = show_number,
        hint: str | None = None,
    ) -> None:
        self.group, self.name, self.label = group, name, label
        self.integer, self._apply, self._show = integer, apply, show
        self.value: T = value
        """The value in force."""
        self.form: viser.GuiFormHandle = gui.add_form(None)
        with self.form:
            self.text: viser.GuiTextHandle = gui.add_text(label, show(value), hint=hint)
        self._shown = self.text.value
        self.text.on_update(lambda e: group.drafts_changed())
        self.form.on_submit(lambda e: group.commit([self], e))

    @property
    def pending(self) -> bool:
        """A draft that is not the value in force (typed and not committed yet)."""
        return self.text.value.strip() != self._shown.strip()

    def parse(self) -> T:
        return parse_number(self.text.value, self.name, integer=self.integer)  # type: ignore[return-value]

    def commit(self) -> str | None:
        """Apply the draft; its message, or None when there was no draft. Raises ValueError (restored)."""
        if not self.pending:
            return None
        try:
            value = self.parse()
            message = self._apply(value)
        except (ValueError, TypeError):
            self.restore()
            raise
        self.value = value
        self._shown = self.text.value
        return message

    def restore(self) -> None:
        """Show the value in force again (the draft is dropped)."""
        self.text.value = self._shown

    def show(self, value: T) -> None:
        """Put ``value`` in force in the field without applying it (the app changed it)."""
        self.value = value
        self._shown = self._show(value)
        self.text.value = self._shown


class FieldGroup:
    """A tab's typed fields: they commit under one lock and share the tab's message and pending lines."""

    def __init__(self, feedback: Feedback, commit_hint: str = "Enter applies a field; so does Apply") -> None:
        self.feedback = feedback
        self.commit_hint = commit_hint
        self.fields: dict[str, TypedField] = {}
        self._lock = threading.RLock()
        self.message: viser.GuiMarkdownHandle | None = None
        self.pending_line: viser.GuiMarkdownHandle | None = None

    def add(
        self,
        gui: viser.GuiApi,
        name: str,
        label: str,
        value: T,
        apply: Callable[[T], str],
        *,
        integer: bool = False,
        show: Callable[[T], str] = show_number,
        hint: str | None = None,
    ) -> TypedField[T]:
        field = TypedField(self, gui, name, label, value, apply, integer=integer, show=show, hint=hint)
        self.fields[name] = field
        return field

    def add_lines(self, gui: viser.GuiApi, apply_button: bool = True) -> None:
        """The pending line, the "Apply typed values" button and the message line, in that order."""
        self.pending_line = gui.add_markdown("")
        if apply_button:
            self.apply_button: viser.GuiButtonHandle = gui.add_button(
                "Apply typed values", icon=viser.Icon.CHECK
            )
            self.apply_button.on_click(lambda e: self.commit(list(self.fields.values()), e))
        self.message = gui.add_markdown("")

    def pending(self) -> list[TypedField]:
        return [f for f in self.fields.values() if f.pending]

    def drafts_changed(self) -> None:
        with self._lock:
            line = self.pending_line
            if line is None:
                return
            waiting = self.pending()
            text = (
                "✎ typed, not applied yet: "
                + ", ".join(f"{f.label} = `{f.text.value.strip()}`" for f in waiting)
                + f" ({self.commit_hint})"
                if waiting
                else ""
            )
            if line.content != text:
                line.content = text

    def commit(self, fields: list[TypedField], event: viser.GuiEvent | None = None) -> bool:
        """Commit each field's draft on its own; True if none was refused. Messages go to the tab's line."""
        with self._lock:
            done: list[str] = []
            refused: list[str] = []
            for field in fields:
                try:
                    message = field.commit()
                except (ValueError, TypeError) as e:
                    refused.append(str(e))
                    continue
                if message:
                    done.append(message)
            self.drafts_changed()
            if self.message is not None:
                if refused:
                    self.feedback.report(self.message, "; ".join(refused), event)
                    if done:
                        self.message.content += " · " + " · ".join(done)
                elif done:
                    self.message.content = " · ".join(done)
            return not refused
