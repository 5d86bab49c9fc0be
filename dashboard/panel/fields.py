"""Typed number fields: what a person types is applied exactly, once, when they press Enter.

viser 1.1.1's number input sends every keystroke (typing ``30`` applies 3, then 30), its Mantine widget
drops ``e`` (``4e-5`` cannot be typed) and clamps to min/max when the field is left. Its client also sends
every GUI message through one 50 ms throttle that keeps only the newest message: a separate "commit"
message (a form's submit on Enter, a button click) that follows keystrokes within 50 ms - a fast typist,
or a page busy drawing that handles queued keys in one burst - replaces the last keystrokes, which never
reach the server. So each field here is a one-line *multiline* text input: Enter types a newline into
the value itself, the newest message then carries both the text and the commit, and the server applies
exactly that text when it sees the newline. Keystrokes without Enter only change the draft, which the tab
names as "typed, not applied yet" (the "Apply typed values" button commits every draft, for a person who
Tabs from field to field). A commit parses the text (``dashboard.typed``) and lets the tab apply it (the
core's dataclass validates); a refusal names the field by its label (the core's message names the dataclass
field: ``in_labels`` puts the labels in), shows the value in force again and changes nothing.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import Generic, TypeVar

import viser

from dashboard.panel.widgets import Feedback
from dashboard.typed import in_labels, parse_number, show_number

T = TypeVar("T", int, float)

ONE_LINE_CSS = """<style>
.mantine-Textarea-input { min-height: 0 !important; max-height: 1.625rem !important;
  overflow: hidden; resize: none !important; white-space: nowrap; line-height: 1.5rem;
  padding-top: 0 !important; padding-bottom: 0 !important; }
</style>"""
"""viser draws a multiline text input two rows tall (its autosize sets an inline ``height``, which only
``max-height`` overrides); the typed fields are one line. They and the Presenter folder's control-token field
(``dashboard.access``, the same Enter commit) are the only multiline inputs. Added once per panel with
``GuiApi.add_html``."""

LABELS_FOR_FIELDS_JS = """(() => {
  if (window.__dashboardLabelsTied) return;
  window.__dashboardLabelsTied = true;
  const labelable = (e) => e !== null && /^(INPUT|TEXTAREA|SELECT)$/.test(e.tagName);
  const tie = () => {
    for (const label of document.querySelectorAll("label[for]")) {
      if (labelable(document.getElementById(label.htmlFor))) continue;
      const row = label.closest(".mantine-Flex-root");
      const input = row && row.querySelector("textarea, input:not([type=hidden]), select");
      if (input && input.id) label.htmlFor = input.id;
    }
  };
  let queued = false;
  new MutationObserver(() => {
    if (queued) return;
    queued = true;
    setTimeout(() => { queued = false; tie(); }, 100);
  }).observe(document.body, { childList: true, subtree: true });
  tie();
})();"""
"""viser labels a text input with ``<label for=UUID>`` but gives the input Mantine's own id, so the label
names nothing: a screen reader reads the fields unnamed and ``get_by_label`` finds none. This points each
such label at the input in its row, and again whenever the page adds elements (a tab's content mounts, a
page's own Presenter folder appears). Run once per page (``viser_internals.run_javascript``)."""


class AskFirst(Exception):
    """What a tab's apply function raises when the value would discard something (a finished result): the
    message asks to confirm; nothing is applied and the draft stays in the field, so Enter again (or the
    tab's confirm button) commits it."""


def draft_of(text: str) -> str:
    """The typed text without the newline(s) Enter put in it."""
    return text.replace("\r", "").replace("\n", "").strip()


class TypedField(Generic[T]):
    """One number: a text input, the value in force, and how to apply a new one.

    ``name`` is its key in the group and, unless ``code`` says otherwise, the dataclass field a refusal of
    it names; ``labels`` maps the code names its messages may use to the labels shown (default: those of
    its group's fields).
    """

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
        code: str | None = None,
        labels: Mapping[str, str] | None = None,
    ) -> None:
        self.group, self.name, self.label = group, name, label
        self.code = name if code is None else code
        self._labels = labels
        self.integer, self._apply, self._show = integer, apply, show
        self.value: T = value
        """The value in force."""
        self._shown = show(value)
        self.text: viser.GuiTextHandle = gui.add_text(label, self._shown, multiline=True, hint=hint)
        self._quiet = False
        self.on_draft: Callable[[str], None] | None = None
        """Called with the draft after each keystroke that is not Enter (a tab that asked to confirm a value
        forgets it when the draft changes)."""
        self.text.on_update(self._on_text)

    def _on_text(self, event: viser.GuiEvent) -> None:
        if self._quiet:
            return
        if "\n" in self.text.value or "\r" in self.text.value:  # Enter
            self.group.commit([self], event)
        else:
            if self.on_draft is not None:
                self.on_draft(self.draft)
            self.group.drafts_changed()

    @property
    def draft(self) -> str:
        return draft_of(self.text.value)

    @property
    def pending(self) -> bool:
        """A draft that is not the value in force (typed and not committed yet)."""
        return self.draft != self._shown.strip()

    def commit(self) -> str | None:
        """Apply the draft; its message, or None when there was no draft. Raises ValueError (restored), or
        AskFirst (the draft is kept, nothing applied)."""
        if not self.pending:
            self.resend(self._shown)  # Enter on the value in force: drop the newline
            return None
        try:
            value: T = parse_number(self.draft, self.label, integer=self.integer)  # type: ignore[assignment]
        except ValueError:
            self.restore()
            raise
        try:
            message = self._apply(value)
        except AskFirst:
            self.resend(self.draft)  # Enter's newline dropped, the draft kept for a second Enter
            raise
        except (ValueError, TypeError) as e:
            typed = self.draft
            self.restore()
            raise ValueError(in_labels(str(e), self.labels, own=self.code, typed=typed)) from None
        self.value = value
        self._shown = self.draft
        self.resend(self._shown)
        return in_labels(message, self.labels)

    @property
    def labels(self) -> Mapping[str, str]:
        """The code names this field's messages may use, and the labels a person sees for them."""
        return self.group.labels if self._labels is None else self._labels

    def restore(self) -> None:
        """Show the value in force again (the draft is dropped)."""
        self.resend(self._shown)

    def show(self, value: T) -> None:
        """Put ``value`` in force in the field without applying it (the app changed it)."""
        self.value = value
        self._shown = self._show(value)
        self.resend(self._shown)

    def resend(self, text: str) -> None:
        """Make every page show ``text``.

        Assigning the value the server already holds sends nothing, and the page may show something else
        (keystrokes that never arrived), so the text is then cleared first.
        """
        self._quiet = True
        try:
            if self.text.value == text:
                self.text.value = "" if text else " "
            self.text.value = text
        finally:
            self._quiet = False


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
        code: str | None = None,
        labels: Mapping[str, str] | None = None,
    ) -> TypedField[T]:
        field = TypedField(
            self,
            gui,
            name,
            label,
            value,
            apply,
            integer=integer,
            show=show,
            hint=hint,
            code=code,
            labels=labels,
        )
        self.fields[name] = field
        return field

    @property
    def labels(self) -> dict[str, str]:
        """Each field's code name (the dataclass field) and its label."""
        return {f.code: f.label for f in self.fields.values()}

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
                + ", ".join(f"{f.label} = `{f.draft}`" for f in waiting)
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
            asked: list[str] = []
            for field in fields:
                try:
                    message = field.commit()
                except AskFirst as question:
                    asked.append(str(question))
                    continue
                except (ValueError, TypeError) as e:
                    refused.append(str(e))
                    continue
                if message:
                    done.append(message)
            self.drafts_changed()
            if self.message is not None:
                if refused:
                    self.feedback.report(self.message, "; ".join(refused), event)
                elif asked:
                    self.feedback.ask(self.message, " ".join(asked), event)
                if not asked:
                    self.feedback.drop_question(event)
                if (refused or asked) and done:
                    self.message.content += " · " + " · ".join(done)
                elif done:
                    self.message.content = " · ".join(done)
                if refused and asked:
                    self.message.content += " · ❓ " + " ".join(asked)
            return not refused
