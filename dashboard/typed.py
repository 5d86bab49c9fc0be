"""Numbers as a person types them: parsed from the text exactly, or refused in one line naming the field.

Pure (no viser): the panel's typed fields (``dashboard.panel.fields``) call these when a value is committed.
The core's dataclasses name a refused value by their field (``mass_kg must be ...``); ``in_labels`` turns
that into the label the person sees (``Mass m (kg) must be ...``) at the dashboard's edge.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping


def parse_number(text: str, name: str, integer: bool = False) -> float | int:
    """``text`` as a finite number (``4e-5``, ``0.004``, `` 30 ``), or an int when ``integer``.

    Raises ``ValueError("<name> must be ..., got '<text>'")``: nothing is rounded, clamped or guessed, so
    ``2.5`` for an integer or ``abc`` is refused rather than turned into something the person did not type.
    """
    raw = text.strip()
    kind = "an integer" if integer else "a number"
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{name} must be {kind}, got {text!r}") from None
    if "_" in raw or not math.isfinite(value):
        raise ValueError(f"{name} must be {kind}, got {text!r}")
    if integer:
        if value != int(value):
            raise ValueError(f"{name} must be an integer, got {text!r}")
        return int(value)
    return value


def show_number(value: float | int) -> str:
    """The text a field shows for a value in force: integers as such, floats with up to 12 digits."""
    if isinstance(value, bool):
        raise TypeError("a bool is not a number to show")
    if isinstance(value, int):
        return str(value)
    return f"{value:.12g}"


def in_labels(
    message: str, labels: Mapping[str, str], own: str | None = None, typed: str | None = None
) -> str:
    """``message`` with every code name of ``labels`` (a dataclass field: ``num_propellers``) put as the
    label the person sees (``Propellers n_p``).

    A refusal of the field ``own`` itself (``"<own> must be <rule>, got <value>"``) ends with the text as
    ``typed``, not the core's value: a field shown in Mbit is refused with what was typed, not in bits.
    Only whole names are replaced (``speed_mps`` in ``max_speed_mps`` is not).
    """
    if own is not None and typed is not None and message.startswith(f"{own} must be "):
        head, got, _ = message.rpartition(", got ")
        if got:
            message = f"{head}, got {typed}"
    if not labels:
        return message
    names = "|".join(re.escape(name) for name in sorted(labels, key=len, reverse=True))
    return re.sub(rf"(?<!\w)({names})(?!\w)", lambda m: labels[m.group(1)], message)
