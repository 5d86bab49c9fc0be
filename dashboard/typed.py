"""Numbers as a person types them: parsed from the text exactly, or refused in one line naming the field.

Pure (no viser): the panel's typed fields (``dashboard.panel.fields``) call these when a value is committed.
"""

from __future__ import annotations

import math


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
