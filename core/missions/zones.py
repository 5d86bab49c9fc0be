"""Reading no-fly zones from a GeoJSON file into a scenario's frame (``load_no_fly``, ``with_no_fly``).

The file is a FeatureCollection of Polygon and MultiPolygon features; each polygon's outer ring is a zone
(its holes are not kept: the whole ring is no-fly, the safe side), named by the feature's ``name`` property
or its number. Coordinates are WGS84 [lon, lat] (RFC 7946), turned into the scenario's local frame with
``core.missions.geo``, when the scenario has a geographic origin; they are metres in the scenario frame
(x east, y north) when it has none (the generated paper scenario), or when the collection says so with the
top-level member ``"crs": "local metric, metres"`` (what the exports write for a metric scenario).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from core.missions import geo
from core.missions.importers import METRIC_CRS
from core.model.nofly import DEFAULT_CLEARANCE_M, NoFlyError, NoFlyZones
from core.model.scenario import Scenario, ScenarioError


class NoFlyFileError(ScenarioError):
    """A no-fly GeoJSON file cannot be read; the message names the file, the feature and the problem."""


def _ring(ring: Any, geographic: bool) -> list[tuple[float, float]]:
    if not isinstance(ring, list) or not ring:
        raise ValueError("a polygon's outer ring must be a non-empty list of positions")
    out = []
    for k, pos in enumerate(ring):
        if not (isinstance(pos, list) and len(pos) >= 2):
            raise ValueError(f"position {k} of the outer ring must be [x, y] or [lon, lat]")
        a, b = pos[0], pos[1]
        if not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (a, b)
        ):
            raise ValueError(f"position {k} of the outer ring has a non-numeric or non-finite coordinate")
        if geographic and not (-180.0 <= a <= 180.0 and -90.0 <= b <= 90.0):
            raise ValueError(f"position {k} [{a:g}, {b:g}] is not a [lon, lat] in degrees")
        out.append((float(a), float(b)))
    return out


def load_no_fly(
    path: str | Path, origin: tuple[float, float] | None, clearance_m: float = DEFAULT_CLEARANCE_M
) -> NoFlyZones:
    """The zones of a GeoJSON file in the frame of a scenario whose origin is ``origin`` (None: metres).

    Raises ``NoFlyFileError`` in one line naming the file (and the feature) for bad input.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise NoFlyFileError(f"{p}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise NoFlyFileError(f"{p}: not UTF-8 text") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise NoFlyFileError(f"{p}: not valid JSON (line {e.lineno}: {e.msg})") from None
    except RecursionError:
        raise NoFlyFileError(f"{p}: not valid JSON (nested too deeply)") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise NoFlyFileError(f"{p}: expected a GeoJSON FeatureCollection of Polygon / MultiPolygon features")
    crs = doc.get("crs")
    if crs not in (None, METRIC_CRS):
        raise NoFlyFileError(
            f'{p}: unsupported crs {json.dumps(crs)[:60]}; give WGS84 [lon, lat] or "crs": "{METRIC_CRS}"'
        )
    geographic = origin is not None and crs is None
    features = doc.get("features")
    if not isinstance(features, list) or not features:
        raise NoFlyFileError(f"{p}: 'features' must be a non-empty list")
    polygons, names = [], []
    for number, feature in enumerate(features, start=1):
        where = f"{p} feature {number}"
        if not isinstance(feature, dict) or not isinstance(feature.get("geometry"), dict):
            raise NoFlyFileError(f"{where}: must be a Feature with a geometry")
        geom = feature["geometry"]
        props = feature.get("properties") if isinstance(feature.get("properties"), dict) else {}
        name = str(props.get("name", f"feature {number}"))
        kind, coords = geom.get("type"), geom.get("coordinates")
        if kind == "Polygon":
            parts = [coords]
        elif kind == "MultiPolygon" and isinstance(coords, list):
            parts = coords
        else:
            raise NoFlyFileError(f"{where}: geometry type is {kind!r}, expected 'Polygon' or 'MultiPolygon'")
        for k, rings in enumerate(parts):
            if not isinstance(rings, list) or not rings:
                raise NoFlyFileError(f"{where}: a polygon must be a non-empty list of rings")
            try:
                ring = np.array(_ring(rings[0], geographic))
            except ValueError as e:
                raise NoFlyFileError(f"{where}: {e}") from None
            if geographic:
                x, y = geo.to_local(ring[:, 1], ring[:, 0], origin)
                ring = np.column_stack([x, y])
                far = float(np.hypot(x, y).max())
                if far > geo.MAX_RADIUS_M:
                    raise NoFlyFileError(
                        f"{where}: {far / 1000:.1f} km from the scenario's origin, beyond the local frame's "
                        f"{geo.MAX_RADIUS_M / 1000:g} km"
                    )
            polygons.append(ring)
            names.append(name if len(parts) == 1 else f"{name} (part {k + 1})")
    try:
        return NoFlyZones(tuple(polygons), tuple(names), clearance_m)
    except NoFlyError as e:
        raise NoFlyFileError(f"{p}: {e}") from None


def with_no_fly(scenario: Scenario, path: str | Path, clearance_m: float = DEFAULT_CLEARANCE_M) -> Scenario:
    """``scenario`` with the zones of ``path`` (``load_no_fly`` in its frame); one-line ``ScenarioError``s
    name the file for a zone the scenario cannot take (over its base, all of a cluster, an explicit-distance
    instance)."""
    zones = load_no_fly(path, scenario.origin_latlon, clearance_m)
    try:
        return dataclasses.replace(scenario, no_fly=zones)
    except ScenarioError as e:
        raise NoFlyFileError(f"{path}: {e}") from None
