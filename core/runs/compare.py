"""Two to four recorded runs side by side: their energy curves, best routes and the settings that differ.

``load_runs`` reads each run folder (config.json, history.jsonl, best.json) into a ``ComparedRun``: the best
energy per epoch as the run's own energy chart prices it (the history's ``best_energy_j``, the best route
over its sorties), the best route (sinks and visiting order in its scenario) and the run's settings as flat
``section.field`` names (``run_settings``). ``differing_settings`` lists the settings whose values are not
the same in every run. A choice of fewer than ``MIN_RUNS`` or more than ``MAX_RUNS`` runs, or a folder that
is unreadable or half-written (no config, no epochs, no best route yet), is refused with a ``RunError`` in
one line naming the run.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.model.params import UavParams
from core.model.scenario import Scenario
from core.results import RouteResult
from core.runs.recorder import BEST, CONFIG, RunError
from core.runs.resume import read_config, read_history

MIN_RUNS, MAX_RUNS = 2, 4
"""How many runs one comparison takes."""

SECTIONS = ("game", "chp", "nop", "uav")
"""The parameter sections of a run's config.json, each a core dataclass (``GameParams``, the two
``AgentParams``, ``UavParams``) listed field by field."""


@dataclass(frozen=True)
class ComparedRun:
    """One recorded run as the comparison reads it."""

    name: str
    """The folder's name (what the Runs tab lists)."""
    path: Path
    epochs: np.ndarray
    """(E,) the history's epochs, 1..E."""
    best_energy_j: np.ndarray
    """(E,) the best route's energy so far at each epoch, over its sorties (J; nan where unknown)."""
    scenario: Scenario | None
    """The scenario the run trained on (None: an explicit-distance instance, no coordinates)."""
    heads: np.ndarray | None
    """(K,) node index of each cluster's sink on the best route (None without a scenario)."""
    order: np.ndarray | None
    """(K,) the clusters in visiting order (None without a scenario)."""
    uav: UavParams
    """The UAV the best route was priced with."""
    best_route_energy_j: float
    """The best route's energy over its sorties (best.json's ``energy_j``)."""
    settings: dict[str, Any]
    """``run_settings`` of the run's config."""


@dataclass(frozen=True)
class Difference:
    """A setting whose value is not the same in every compared run."""

    setting: str
    values: tuple[Any, ...]
    """One value per run, in the runs' order."""


def check_choice(count: int) -> None:
    """Raise ``RunError`` in one line unless ``count`` runs make a comparison (``MIN_RUNS``-``MAX_RUNS``)."""
    if count < MIN_RUNS:
        chosen = "no run" if count == 0 else f"{count} run"
        raise RunError(f"choose {MIN_RUNS} to {MAX_RUNS} runs to compare ({chosen} chosen)")
    if count > MAX_RUNS:
        raise RunError(f"choose {MIN_RUNS} to {MAX_RUNS} runs to compare ({count} chosen)")


def load_runs(run_dirs: list[str | Path]) -> list[ComparedRun]:
    """``load_run`` of each folder, in the order given; ``RunError`` for a bad choice or a bad folder."""
    check_choice(len(run_dirs))
    paths = [Path(p) for p in run_dirs]
    names = [p.name for p in paths]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise RunError(f"{twice}: chosen twice (choose {MIN_RUNS} to {MAX_RUNS} different runs)")
    return [load_run(p) for p in paths]


def load_run(run_dir: str | Path) -> ComparedRun:
    """One run folder's curve, best route and settings; ``RunError`` naming the run if it is unreadable or
    half-written (no config, no history rows, no readable best route)."""
    path = Path(run_dir)
    name = path.name
    try:
        config = read_config(path)
    except RunError as e:
        raise RunError(f"{name}: cannot compare it, {_reason(e, path)}") from None
    try:
        history = read_history(path)
    except OSError as e:
        raise RunError(f"{name}: cannot compare it, history.jsonl is unreadable ({e.strerror})") from None
    if not len(history["epoch"]):
        raise RunError(f"{name}: cannot compare it, no epochs recorded yet")
    try:
        doc = json.loads((path / BEST).read_text())
    except FileNotFoundError:
        raise RunError(f"{name}: cannot compare it, no best route recorded yet (no {BEST})") from None
    except (OSError, ValueError) as e:
        raise RunError(f"{name}: cannot compare it, {BEST} is unreadable ({_short(e)})") from None
    try:
        result = RouteResult.from_dict(doc, source=BEST)
        scenario_doc = result.scenario if result.scenario is not None else config.get("scenario")
        scenario = None if scenario_doc is None else Scenario.from_dict(scenario_doc, source=BEST)
        heads, order = (None, None) if scenario is None else result.check_against(scenario, source=BEST)
        settings = run_settings(config)
    except (ValueError, TypeError, KeyError) as e:
        raise RunError(f"{name}: cannot compare it, {_short(e)}") from None
    return ComparedRun(
        name=name,
        path=path,
        epochs=history["epoch"].astype(np.int64),
        best_energy_j=history["best_energy_j"],
        scenario=scenario,
        heads=heads,
        order=order,
        uav=result.uav,
        best_route_energy_j=float(result.energy_j),
        settings=settings,
    )


def run_settings(config: dict[str, Any]) -> dict[str, Any]:
    """A run's settings from its config.json, as flat names: ``algo``, ``seed``, the scenario's name, size,
    flight height and a fingerprint of its sensors' positions, then every field of ``SECTIONS``
    (``game.nop_epochs``, ``nop.learning_rate``, ``uav.speed_mps``, ...; a section the run has not, such
    as ``chp`` for a baseline without a CHP, gives None)."""
    settings: dict[str, Any] = {
        "algo": config.get("algo"),
        "seed": config.get("seed"),
        "scenario": config.get("instance"),
    }
    scenario = config.get("scenario")
    if isinstance(scenario, dict):
        sensors = scenario.get("sensors") or []
        settings["scenario.sensors"] = len(sensors)
        settings["scenario.clusters"] = len(scenario.get("clusters") or [])
        settings["scenario.flight_height_m"] = scenario.get("flight_height_m")
        settings["scenario.layout"] = _fingerprint(
            {key: scenario.get(key) for key in ("sensors", "base_station", "launch_sites", "clusters")}
        )
    sections = {name: config.get(name) for name in SECTIONS}
    fields = {name: list(value) if isinstance(value, dict) else [] for name, value in sections.items()}
    if sections["chp"] is None:
        fields["chp"] = fields["nop"]  # no CHP plays: its fields, each None, still line up with other runs'
    for name in SECTIONS:
        section = sections[name] if isinstance(sections[name], dict) else {}
        for key in fields[name]:
            settings[f"{name}.{key}"] = section.get(key)
    return settings


def differing_settings(runs: list[ComparedRun]) -> list[Difference]:
    """The settings whose values are not the same in every run, in the first run's order (then those only
    later runs have); a setting a run lacks counts as None."""
    names: list[str] = []
    for run in runs:
        names.extend(n for n in run.settings if n not in names)
    out = []
    for name in names:
        values = tuple(run.settings.get(name) for run in runs)
        if any(not _same(values[0], v) for v in values[1:]):
            out.append(Difference(name, values))
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b or (_number(a) and _number(b) and a == b)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fingerprint(doc: Any) -> str:
    """Eight hex digits that change when the sensors, clusters, base or launch sites change."""
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:8]


def _reason(error: RunError, path: Path) -> str:
    """``read_config``'s message without the folder's path (the caller names the run)."""
    text = str(error)
    if text.startswith(f"{path / CONFIG}: "):
        return f"{CONFIG}: {text[len(str(path / CONFIG)) + 2 :]}"
    if text.startswith(f"{path}: "):
        return text[len(str(path)) + 2 :]
    return text


def _short(error: Exception) -> str:
    """An exception's message on one line."""
    text = str(error.args[0]) if isinstance(error, KeyError) and error.args else str(error)
    return " ".join(text.split()) or type(error).__name__
