"""One browser tab's visibility of the shared scene's nodes, sent to that tab alone.

The shared nodes are broadcast with their shared visibility and this tab's visibility goes to it alone, on
two streams whose order viser does not keep: a node's broadcast "visible" may come after this tab's
"hidden" (a new tab's page load takes seconds on a slow machine). So after the shared scene is (re)built the
tab sends its visibility again a few times (``RESEND_AFTER_S``), and then now and then.
"""

from __future__ import annotations

import viser

from dashboard import viser_internals

RESEND_AFTER_S = (1.0, 2.0, 4.0, 7.0, 11.0, 16.0, 22.0, 30.0)
"""When the tab sends its visibility again after the shared nodes were (re)built, in seconds."""
RESEND_EVERY_S = 30.0
"""How often it sends it again after that."""


class SharedNodeVisibility:
    """What the tab last sent for each shared node, and when it sends it all again.

    Args:
        client: the browser tab.
    """

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        self._sent: dict[str, bool] = {}
        self._resends: list[float] = []

    def send_again_from(self, now: float) -> None:
        """The shared nodes were (re)built at ``now``: send everything now and at ``RESEND_AFTER_S``."""
        self._sent = {}
        self._resends = [now + s for s in RESEND_AFTER_S]

    def send_again_if_due(self, now: float) -> None:
        """Send everything again if a resend is due."""
        if self._resends and now >= self._resends[0]:
            self._sent = {}
            self._resends = [t for t in self._resends if t > now] or [now + RESEND_EVERY_S]

    def apply(self, want: dict[str, bool]) -> None:
        """Send ``want`` ({node name: visible}) where it differs from what the tab was last sent."""
        for name, visible in want.items():
            if self._sent.get(name) != visible:
                self._sent[name] = visible
                viser_internals.send_node_visibility(self.client, name, visible)
