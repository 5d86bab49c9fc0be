"""What the control panel may ask of the dashboard: a narrow protocol, so the panel never sees the app.

``dashboard.app.DashboardApp`` implements it; a test can hand the panel any object with these members.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from core.game.events import Command, Snapshot
from core.model.params import GameParams, ScenarioParams
from core.model.radio import SinkCandidates
from core.model.scenario import Scenario
from core.runs.catalogue import RunInfo
from dashboard.training import GameSettings
from dashboard.view_options import ViewOptions


@dataclass(frozen=True)
class PanelConfig:
    """The start-up facts the panel shows or checks against."""

    scenario_seed: int = 0
    max_upload_bytes: int = 5_000_000
    runs_root: Path | None = None


class Controller(Protocol):
    """Every call the panel's callbacks make; each validates nothing the panel has not validated already."""

    @property
    def settings(self) -> GameSettings:
        """What Reset builds the next game from."""
        ...

    @property
    def view(self) -> ViewOptions: ...

    @property
    def latest(self) -> Snapshot | None:
        """The game's newest snapshot (None before the first)."""
        ...

    def post(self, command: Command) -> None:
        """Hand a command to the training thread (it applies it between epochs)."""
        ...

    def start(self) -> None: ...

    def pause(self) -> None: ...

    def resume(self) -> None: ...

    def reset(self) -> None:
        """A new game from ``settings``, waiting for Start."""
        ...

    def update_settings(self, **changes: object) -> GameSettings: ...

    def set_flight_height(self, height_m: float) -> None: ...

    def check_radio_range(self, radio_range_m: float | None) -> tuple[GameParams, SinkCandidates]:
        """Raise ValueError (in one line) if the range is refused; change nothing."""
        ...

    def set_radio_range(self, radio_range_m: float | None) -> str:
        """Hold the sinks to a radio range (None: unlimited): a new game; raises ValueError naming it."""
        ...

    def set_view(self, **changes: object) -> None: ...

    def new_scenario(self, params: ScenarioParams, seed: int) -> Scenario: ...

    def load_scenario_bytes(self, name: str, content: bytes) -> Scenario: ...

    def load_sensors_bytes(self, name: str, content: bytes, num_clusters: int, seed: int = 0) -> Scenario: ...

    def export_plan(self, fmt: str) -> tuple[str, bytes]: ...

    def runs(self) -> list[RunInfo]: ...

    def resume_run(self, run_dir: str | Path) -> RunInfo: ...
