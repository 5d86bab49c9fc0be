"""Read a real deployment (sensor positions) from CSV or GeoJSON into a ``Scenario``.

CSV: UTF-8 text with a header row. The delimiter is the first of ``,`` ``;`` tab found in the header.
Column names are case-insensitive:

    x, y                    metres in a local frame                 } one pair or the other
    lat, lon                degrees (also latitude, longitude, lng) }
    id                      optional integer sensor id (default: 0, 1, ... in file order)
    cluster                 optional integer cluster id
    data_volume_bits        optional, per sensor; a cluster's volume is the sum over its sensors

Other columns are ignored. Blank lines are skipped; line numbers in errors count every physical line.

GeoJSON (RFC 7946): a FeatureCollection of Point features, coordinates [lon, lat] (an altitude, if any, is
ignored), properties ``id``, ``cluster``, ``data_volume_bits`` as for CSV (a Feature's own ``id`` member is
used when the properties have none). Features are numbered from 1 in errors. A file written by
``core.missions.exporters.to_geojson`` reads back directly: features whose property ``kind`` is
``"route"`` or ``"sink"`` are skipped, one with ``kind: "base"`` gives the base station, those with
``kind: "launch_site"`` the launch sites (``Scenario.launch_sites``), and a top-level
``"crs": "local metric, metres"`` marks coordinates as metres [x, y] instead of degrees.

Geographic input is projected with ``core.missions.geo`` around the sensors' centroid, which the Scenario
keeps as ``origin_latlon``; a sensor more than ``geo.MAX_RADIUS_M`` from it is refused.

Clusters: taken from the file when it gives them (ids as written, at least 2), otherwise formed by k-means
into ``num_clusters`` groups (``core.missions.clustering``; ``balanced=True``: sizes differ by at most one).

Every problem raises ``SensorImportError`` with one line naming the file, the line or feature and the value;
the Scenario is built only after the whole file has been read and checked.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.missions import geo
from core.missions.clustering import balanced_kmeans, kmeans
from core.model.scenario import Scenario, ScenarioError

METRIC_CRS = "local metric, metres"
"""Top-level ``crs`` member of a GeoJSON file whose coordinates are local metres (see ``exporters``)."""
MAX_ABS_METRES = 1.0e8
"""Largest |x| or |y| (m) accepted for metric input (beyond any deployment, short of overflow)."""
CSV_SUFFIXES = (".csv", ".txt", ".tsv")
GEOJSON_SUFFIXES = (".geojson", ".json")

_ALIASES = {
    "x": "x",
    "y": "y",
    "lat": "lat",
    "latitude": "lat",
    "lon": "lon",
    "longitude": "lon",
    "lng": "lon",
    "id": "id",
    "cluster": "cluster",
    "data_volume_bits": "data_volume_bits",
}
_INT64 = 2**63


class SensorImportError(ScenarioError):
    """A sensor file cannot be imported; the one-line message names the file, the place and the problem."""


@dataclass
class _Table:
    """What a file holds, checked cell by cell, not yet a Scenario. ``where[i]``: 'line 7' or 'feature 4'."""

    geographic: bool
    coords: list[tuple[float, float]] = field(default_factory=list)  # (x, y) or (lat, lon)
    where: list[str] = field(default_factory=list)
    ids: list[int | None] = field(default_factory=list)
    clusters: list[int | None] = field(default_factory=list)
    volumes: list[float | None] = field(default_factory=list)
    base: tuple[float, float] | None = None  # from a GeoJSON 'base' feature, same units as coords
    base_where: str = ""
    sites: list[tuple[float, float]] = field(default_factory=list)  # GeoJSON 'launch_site' features
    sites_where: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------------------------- cells


def _number(raw: Any, label: str) -> float:
    """A finite float from a CSV cell (str) or a JSON number; ``ValueError`` with the message to show.

    ``label`` names the value in messages: "column 'x'" (a CSV cell: text), anything else (a JSON value,
    which must be a number: "1.5" in quotes is refused).
    """
    if isinstance(raw, str) and label.startswith("column "):
        text = raw.strip()
        if not text:
            raise ValueError(f"{label} is empty")
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{label} is not a number: {raw!r}") from None
    elif isinstance(raw, (int, float)) and not isinstance(raw, bool):
        try:
            value = float(raw)
        except OverflowError:
            raise ValueError(f"{label} is out of range: {raw!r}") from None
    else:
        raise ValueError(f"{label} is not a number: {json.dumps(raw)[:40]}")
    if math.isnan(value):
        raise ValueError(f"NaN in {label}")
    if math.isinf(value):
        raise ValueError(f"{label} is infinite: {raw!r}")
    return value


def _integer(raw: Any, label: str) -> int:
    """An integer (written 12 or 12.0) in the int64 range, from a CSV cell or a JSON value."""
    text = isinstance(raw, str) and label.startswith("column ")
    if text and not raw.strip():
        raise ValueError(f"{label} is empty")
    value: int | None = raw if isinstance(raw, int) and not isinstance(raw, bool) else None
    if value is None and text:
        with contextlib.suppress(ValueError):
            value = int(raw.strip())
    if value is None:
        try:
            f = _number(raw, label)
        except ValueError:
            f = math.nan
        if not f.is_integer():
            shown = repr(raw) if text else json.dumps(raw)[:40]
            raise ValueError(f"{label} is not an integer: {shown}")
        value = int(f)
    if not -_INT64 <= value < _INT64:
        raise ValueError(f"{label} is out of range: {raw!r}")
    return value


def _volume(raw: Any, label: str) -> float:
    v = _number(raw, label)
    if v < 0:
        raise ValueError(f"{label} must be >= 0, got {v:g}")
    return v


def _coordinate_pair(a: Any, b: Any, geographic: bool, labels: tuple[str, str]) -> tuple[float, float]:
    """(x, y) or (lat, lon), range-checked."""
    first, second = _number(a, labels[0]), _number(b, labels[1])
    if geographic:
        if not -90.0 <= first <= 90.0:
            raise ValueError(f"latitude {first:g} out of range [-90, 90]")
        if not -180.0 <= second <= 180.0:
            raise ValueError(f"longitude {second:g} out of range [-180, 180]")
    else:
        for label, v in zip(labels, (first, second)):
            if abs(v) > MAX_ABS_METRES:
                raise ValueError(f"{label} = {v:g} is out of range (at most {MAX_ABS_METRES:g} m from 0)")
    return first, second


# --------------------------------------------------------------------------------------------- readers


def _decode(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SensorImportError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SensorImportError(
            f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start})"
        ) from None
    if not text.strip():
        raise SensorImportError(f"{path}: file is empty")
    return text


def _read_csv(path: Path, text: str) -> _Table:
    first_line = next((line for line in text.splitlines() if line.strip()), "")
    delimiter = next((d for d in (",", ";", "\t") if d in first_line), ",")
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter, strict=True)
    header: list[str] | None = None
    columns: dict[str, int] = {}
    table: _Table | None = None
    try:
        for row in reader:
            line = reader.line_num
            if not row or all(not cell.strip() for cell in row):
                continue
            if header is None:
                header = [cell.strip().lower() for cell in row]
                for i, name in enumerate(header):
                    key = _ALIASES.get(name)
                    if key is None:
                        continue
                    if key in columns:
                        raise SensorImportError(
                            f"{path} line {line}: the header names '{key}' twice "
                            f"(columns {columns[key] + 1} and {i + 1})"
                        )
                    columns[key] = i
                table = _table_for(path, columns)
                continue
            if len(row) != len(header):
                raise SensorImportError(
                    f"{path} line {line}: {len(row)} fields, the header has {len(header)}"
                )
            where = f"line {line}"
            names = ("lat", "lon") if table.geographic else ("x", "y")
            labels = (f"column '{names[0]}'", f"column '{names[1]}'")
            try:
                pair = _coordinate_pair(
                    row[columns[names[0]]], row[columns[names[1]]], table.geographic, labels
                )
                cell = {key: row[i] for key, i in columns.items()}
                sensor_id = _integer(cell["id"], "column 'id'") if "id" in cell else None
                cluster = _integer(cell["cluster"], "column 'cluster'") if "cluster" in cell else None
                volume = (
                    _volume(cell["data_volume_bits"], "column 'data_volume_bits'")
                    if "data_volume_bits" in cell
                    else None
                )
            except ValueError as e:
                raise SensorImportError(f"{path} {where}: {e}") from None
            _append(table, pair, where, sensor_id, cluster, volume)
    except csv.Error as e:
        raise SensorImportError(f"{path} line {reader.line_num}: not valid CSV ({e})") from None
    if header is None:
        raise SensorImportError(f"{path}: file is empty")
    if not table.coords:
        raise SensorImportError(f"{path}: no sensors (the file has a header but no rows)")
    return table


def _table_for(path: Path, columns: dict[str, int]) -> _Table:
    metric = "x" in columns or "y" in columns
    geographic = "lat" in columns or "lon" in columns
    if metric and geographic:
        raise SensorImportError(f"{path}: give either x,y (metres) or lat,lon (degrees), not both")
    if not metric and not geographic:
        raise SensorImportError(
            f"{path}: missing columns: need x,y (metres) or lat,lon (degrees) in the header"
        )
    for name in ("lat", "lon") if geographic else ("x", "y"):
        if name not in columns:
            raise SensorImportError(f"{path}: missing column '{name}'")
    return _Table(geographic=geographic)


def _append(
    table: _Table,
    pair: tuple[float, float],
    where: str,
    sensor_id: int | None,
    cluster: int | None,
    volume: float | None,
) -> None:
    table.coords.append(pair)
    table.where.append(where)
    table.ids.append(sensor_id)
    table.clusters.append(cluster)
    table.volumes.append(volume)


def _read_geojson(path: Path, text: str) -> _Table:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise SensorImportError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
    except RecursionError:
        raise SensorImportError(f"{path}: not valid JSON (nested too deeply)") from None
    if not isinstance(doc, dict):
        raise SensorImportError(
            f"{path}: the top level must be a GeoJSON FeatureCollection object, "
            f"got a JSON {type(doc).__name__}"
        )
    if doc.get("type") != "FeatureCollection":
        raise SensorImportError(f"{path}: GeoJSON type is {doc.get('type')!r}, expected 'FeatureCollection'")
    crs = doc.get("crs")
    if crs is None or crs == METRIC_CRS:
        geographic = crs is None
    elif isinstance(crs, dict) and any(tag in json.dumps(crs) for tag in ("CRS84", "4326")):
        geographic = True  # a GeoJSON-2008 crs naming WGS84 lon/lat
    else:
        raise SensorImportError(
            f"{path}: unsupported crs {json.dumps(crs)[:60]}; coordinates must be "
            f"WGS84 [lon, lat] (RFC 7946) or the local metric frame "
            f'("crs": "{METRIC_CRS}")'
        )
    features = doc.get("features")
    if not isinstance(features, list):
        raise SensorImportError(f"{path}: 'features' must be a list")
    table = _Table(geographic=geographic)
    for number, feature in enumerate(features, start=1):
        where = f"feature {number}"
        try:
            _read_feature(table, feature, where)
        except ValueError as e:
            raise SensorImportError(f"{path} {where}: {e}") from None
    if not table.coords:
        raise SensorImportError(f"{path}: no sensors (the FeatureCollection has no sensor Point features)")
    return table


def _read_feature(table: _Table, feature: Any, where: str) -> None:
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        got = feature.get("type") if isinstance(feature, dict) else type(feature).__name__
        raise ValueError(f"type is {got!r}, expected 'Feature'")
    props = feature.get("properties")
    if props is None:
        props = {}
    if not isinstance(props, dict):
        raise ValueError("'properties' must be an object or null")
    kind = props.get("kind")
    if kind in ("route", "sink", "no_fly"):
        return  # written by the exporter beside the sensors
    geometry = feature.get("geometry")
    if not isinstance(geometry, dict):
        raise ValueError("has no geometry (a sensor is a Point)")
    if geometry.get("type") != "Point":
        raise ValueError(f"geometry is {geometry.get('type')!r}; only Point features are sensors")
    coords = geometry.get("coordinates")
    if not isinstance(coords, list) or len(coords) not in (2, 3):
        raise ValueError(
            f"Point coordinates must be [{'lon, lat' if table.geographic else 'x, y'}], "
            f"got {json.dumps(coords)[:60]}"
        )
    if table.geographic:
        pair = _coordinate_pair(coords[1], coords[0], True, ("latitude", "longitude"))
    else:
        pair = _coordinate_pair(coords[0], coords[1], False, ("x", "y"))
    if kind == "base":
        if table.base is not None:
            raise ValueError(f"a second base-station feature (the first is {table.base_where})")
        table.base, table.base_where = pair, where
        return
    if kind == "launch_site":
        table.sites.append(pair)
        table.sites_where.append(where)
        return
    raw_id = props.get("id", feature.get("id"))
    sensor_id = None if raw_id is None else _integer(raw_id, "property 'id'")
    cluster = None if props.get("cluster") is None else _integer(props["cluster"], "property 'cluster'")
    volume = (
        None
        if props.get("data_volume_bits") is None
        else _volume(props["data_volume_bits"], "property 'data_volume_bits'")
    )
    _append(table, pair, where, sensor_id, cluster, volume)


# --------------------------------------------------------------------------------------------- import


def read_format(path: str | Path) -> str:
    """'csv' or 'geojson': by the file's suffix, else by its first non-blank character ('{' = GeoJSON)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in CSV_SUFFIXES:
        return "csv"
    if suffix in GEOJSON_SUFFIXES:
        return "geojson"
    return "geojson" if _decode(p).lstrip().startswith("{") else "csv"


def import_sensors(
    path: str | Path,
    *,
    num_clusters: int | None = None,
    seed: int = 0,
    balanced: bool = False,
    base_station: Sequence[float] | None = None,
    flight_height_m: float = 100.0,
) -> Scenario:
    """A Scenario from a CSV or GeoJSON file of sensor positions (formats: see the module docstring).

    Args:
        path: the file; ``.csv``/``.txt``/``.tsv`` are CSV, ``.geojson``/``.json`` GeoJSON, others sniffed.
        num_clusters: K, required when the file gives no clusters (k-means then forms them); when the file
            does give them it must be None or equal to their number.
        seed: seeds the k-means generator (``np.random.default_rng(seed)``).
        balanced: form clusters whose sizes differ by at most one (only when the importer forms them).
        base_station: (x, y) in metres in the scenario's frame (east/north of the origin for geographic
            input); default: a GeoJSON ``kind: "base"`` feature if there is one, else the sensors' centroid.
        flight_height_m: h (m), stored with the scenario.

    Raises:
        SensorImportError: the first problem found, in one line; nothing is returned half-loaded.
    """
    p = Path(path)
    fmt = read_format(p)
    text = _decode(p)
    table = _read_csv(p, text) if fmt == "csv" else _read_geojson(p, text)
    return _build(
        p,
        table,
        num_clusters=num_clusters,
        seed=seed,
        balanced=balanced,
        base_station=base_station,
        flight_height_m=flight_height_m,
    )


def import_regions(
    path: str | Path,
    *,
    num_clusters: int | None = None,
    seed: int = 0,
    balanced: bool = False,
    base_station: Sequence[float] | None = None,
    flight_height_m: float = 100.0,
) -> list[Scenario]:
    """``import_sensors``, split into regions when the deployment is wider than one local frame allows.

    A geographic deployment with a sensor more than ``geo.MAX_RADIUS_M`` from the centroid is grouped into
    the fewest regions R = 2, 3, ... (k-means on the sensors' Earth-centred coordinates, seeded by ``seed``;
    whole clusters when the file gives them) such that every region lies within the limit of its own
    centroid; each region becomes a scenario of its own (origin and base station at its centroid, named
    ``<stem>-region<r>``) with ``num_clusters`` shared in proportion to its sensors (at least 2). Any other
    deployment gives one scenario, exactly as ``import_sensors``.

    Raises ``SensorImportError``: as ``import_sensors``; a ``base_station`` with a split (each region has its
    own frame), or no split into regions of at least 2 sensors fits.
    """
    p = Path(path)
    fmt = read_format(p)
    text = _decode(p)
    table = _read_csv(p, text) if fmt == "csv" else _read_geojson(p, text)
    kwargs = dict(seed=seed, balanced=balanced, flight_height_m=flight_height_m)
    coords = np.array(table.coords, dtype=float)
    if table.geographic and len(coords):
        origin = geo.geographic_centroid(coords[:, 0], coords[:, 1])
        x, y = geo.to_local(coords[:, 0], coords[:, 1], origin)
        wide = float(np.hypot(x, y).max()) > geo.MAX_RADIUS_M
    else:
        wide = False
    if not wide:
        return [_build(p, table, num_clusters=num_clusters, base_station=base_station, **kwargs)]
    if base_station is not None:
        raise SensorImportError(f"{p}: --base cannot be given when the deployment is split into regions")
    if table.sites:
        raise SensorImportError(
            f"{p}: the file's launch sites cannot be kept when the deployment is split into regions "
            "(remove them; import --launch-sites auto chooses each region's own)"
        )
    regions = _regions(p, table, coords, seed)
    n = len(coords)
    out = []
    for r, members in enumerate(regions, start=1):
        sub = _Table(geographic=True)
        for i in members:
            _append(sub, table.coords[i], table.where[i], table.ids[i], table.clusters[i], table.volumes[i])
        k = (
            None
            if num_clusters is None
            else max(2, min(len(members), round(num_clusters * len(members) / n)))
        )
        out.append(_build(p, sub, num_clusters=k, base_station=None, name=f"{p.stem}-region{r}", **kwargs))
    return out


def _regions(p: Path, table: _Table, coords: np.ndarray, seed: int) -> list[np.ndarray]:
    """Sensor indices of the fewest k-means regions each within ``geo.MAX_RADIUS_M`` of its centroid."""
    ecef = geo.geodetic_to_ecef(coords[:, 0], coords[:, 1])
    given = all(c is not None for c in table.clusters)
    if given:  # group whole clusters by their mean position
        labels_of = np.array(table.clusters)
        units = sorted(set(table.clusters))
        points = np.array([ecef[labels_of == c].mean(axis=0) for c in units])
        members_of = [np.flatnonzero(labels_of == c) for c in units]
    else:
        points = ecef
        members_of = [np.array([i]) for i in range(len(coords))]
    for r in range(2, len(points) // 2 + 1):
        labels = kmeans(points, r, np.random.default_rng(seed))
        regions = [np.concatenate([members_of[u] for u in np.flatnonzero(labels == g)]) for g in range(r)]
        if any(len(m) < 2 for m in regions):
            continue
        fits = True
        for m in regions:
            origin = geo.geographic_centroid(coords[m, 0], coords[m, 1])
            x, y = geo.to_local(coords[m, 0], coords[m, 1], origin)
            if float(np.hypot(x, y).max()) > geo.MAX_RADIUS_M:
                fits = False
                break
        if fits:
            return [np.sort(m) for m in regions]
    raise SensorImportError(
        f"{p}: no split into regions of at least 2 sensors fits within {geo.MAX_RADIUS_M / 1000:g} km each"
    )


def _plural(where: str) -> str:
    kind, _, number = where.partition(" ")
    return f"{kind}s {number}"


def _all_or_none(p: Path, table: _Table, values: list, name: str) -> bool:
    """True when every sensor has the value, False when none has; an error when only some have."""
    given = [v is not None for v in values]
    if all(given):
        return True
    if not any(given):
        return False
    first_missing = table.where[given.index(False)]
    raise SensorImportError(f"{p} {first_missing}: no '{name}' while other sensors have one")


def _build(
    p: Path,
    table: _Table,
    *,
    num_clusters: int | None,
    seed: int,
    balanced: bool,
    base_station: Sequence[float] | None,
    flight_height_m: float,
    name: str | None = None,
) -> Scenario:
    n = len(table.coords)
    coords = np.array(table.coords, dtype=float)

    # ids
    if _all_or_none(p, table, table.ids, "id"):
        ids = np.array(table.ids, dtype=np.int64)
        seen: dict[int, str] = {}
        for sensor_id, where in zip(table.ids, table.where):
            if sensor_id in seen:
                raise SensorImportError(
                    f"{p}: duplicate sensor id {sensor_id} "
                    f"({_plural(seen[sensor_id])} and {where.partition(' ')[2]})"
                )
            seen[sensor_id] = where
    else:
        ids = np.arange(n, dtype=np.int64)

    # positions in metres
    origin = None
    base_from_file = table.base
    if table.geographic:
        origin = geo.geographic_centroid(coords[:, 0], coords[:, 1])
        x, y = geo.to_local(coords[:, 0], coords[:, 1], origin)
        positions = np.column_stack([x, y])
        radius = np.hypot(x, y)
        far = int(np.argmax(radius))
        if radius[far] > geo.MAX_RADIUS_M:
            raise SensorImportError(
                f"{p} {table.where[far]}: {radius[far] / 1000:.1f} km from the sensors' "
                f"centroid; a local metric frame is accurate only within "
                f"{geo.MAX_RADIUS_M / 1000:g} km (--split-regions writes one scenario per region)"
            )
        if base_from_file is not None:
            bx, by = geo.to_local(base_from_file[0], base_from_file[1], origin)
            if math.hypot(bx, by) > geo.MAX_RADIUS_M:
                raise SensorImportError(
                    f"{p} {table.base_where}: the base station is more than "
                    f"{geo.MAX_RADIUS_M / 1000:g} km from the sensors' centroid"
                )
            base_from_file = (float(bx), float(by))
        sites = []
        for (lat, lon), where in zip(table.sites, table.sites_where):
            sx, sy = geo.to_local(lat, lon, origin)
            if math.hypot(sx, sy) > geo.MAX_RADIUS_M:
                raise SensorImportError(
                    f"{p} {where}: the launch site is more than {geo.MAX_RADIUS_M / 1000:g} km from the "
                    "sensors' centroid"
                )
            sites.append((float(sx), float(sy)))
    else:
        positions = coords
        sites = list(table.sites)

    # clusters
    rng = np.random.default_rng(seed)
    if num_clusters is not None and (
        isinstance(num_clusters, bool) or not isinstance(num_clusters, (int, np.integer))
    ):
        raise SensorImportError(f"{p}: num_clusters must be an integer, got {num_clusters!r}")
    if _all_or_none(p, table, table.clusters, "cluster"):
        cluster_ids = np.array(sorted(set(table.clusters)), dtype=np.int64)
        k = len(cluster_ids)
        if k < 2:
            raise SensorImportError(
                f"{p}: every sensor is in cluster {int(cluster_ids[0])}; a scenario needs at least 2 clusters"
            )
        if num_clusters is not None and num_clusters != k:
            raise SensorImportError(
                f"{p}: the file defines {k} clusters but num_clusters={num_clusters} was "
                "asked for (drop one of the two)"
            )
        if balanced:
            raise SensorImportError(
                f"{p}: balanced clustering applies only when the importer forms the "
                "clusters, but the file gives them"
            )
        index = {int(c): i for i, c in enumerate(cluster_ids)}
        labels = np.array([index[c] for c in table.clusters], dtype=np.int64)
    else:
        if num_clusters is None:
            raise SensorImportError(
                f"{p}: the file gives no clusters; give num_clusters (--clusters K) to form them by k-means"
            )
        k = int(num_clusters)
        if k < 2:
            raise SensorImportError(f"{p}: num_clusters must be >= 2, got {k}")
        if k > n:
            raise SensorImportError(f"{p}: more clusters (K={k}) than sensors ({n})")
        labels = (balanced_kmeans if balanced else kmeans)(positions, k, rng)
        cluster_ids = np.arange(k, dtype=np.int64)

    # data volumes
    volumes = None
    if _all_or_none(p, table, table.volumes, "data_volume_bits"):
        volumes = np.bincount(labels, weights=np.array(table.volumes, dtype=float), minlength=k)
        if not np.all(np.isfinite(volumes)):
            raise SensorImportError(f"{p}: a cluster's summed data_volume_bits overflows")

    # base station
    if base_station is not None:
        try:
            base = np.asarray(base_station, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            base = np.array([np.nan])
        if base.shape != (2,) or not np.all(np.isfinite(base)):
            raise SensorImportError(
                f"{p}: base_station must be two finite numbers (x, y) in metres, got {base_station!r}"
            )
    elif base_from_file is not None:
        base = np.array(base_from_file, dtype=float)
    else:
        base = positions.mean(axis=0)

    try:
        return Scenario(
            positions=positions,
            cluster=labels,
            node_ids=ids,
            cluster_ids=cluster_ids,
            base_station=base,
            flight_height_m=flight_height_m,
            data_volume_bits=volumes,
            distance="euclidean",
            origin_latlon=origin,
            name=p.stem if name is None else name,
            launch_sites=np.array(sites, dtype=float) if sites else None,
        )
    except (ScenarioError, TypeError, ValueError) as e:
        raise SensorImportError(f"{p}: {e}") from None
