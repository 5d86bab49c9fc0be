"""Read GTSPLIB instances (TSPLIB files with a ``GTSP_SET_SECTION``) into a
:class:`~core.model.scenario.Scenario`.

A file is a TSPLIB header of ``KEY : VALUE`` lines (``NAME``, ``TYPE : GTSP``, ``DIMENSION``, ``GTSP_SETS``,
``EDGE_WEIGHT_TYPE``, ``EDGE_WEIGHT_FORMAT``, ``COMMENT``), then the data sections:

* ``NODE_COORD_SECTION``: one ``id x y`` line per node, ids 1..DIMENSION (``EDGE_WEIGHT_TYPE : EUC_2D`` or
  ``ATT``, TSPLIB's pseudo-Euclidean distance, see ``att_distances``);
* ``EDGE_WEIGHT_SECTION``: the weights, as many per line as the writer liked (``EDGE_WEIGHT_TYPE : EXPLICIT``
  with ``EDGE_WEIGHT_FORMAT`` FULL_MATRIX, LOWER_DIAG_ROW, UPPER_DIAG_ROW, LOWER_ROW or UPPER_ROW);
* ``DISPLAY_DATA_SECTION`` (optional, explicit instances only): ``id x y`` lines used as drawing positions;
* ``GTSP_SET_SECTION``: each set is ``<set id> <node> ... -1``, possibly wrapped over several lines;

and an optional ``EOF``. The sets must partition the nodes.

The GLNS library's large files keep their TSPLIB source's ``TYPE`` (``TYPE: TSP (M.~Hofmeister)`` in
207si1032), so a ``TYPE`` whose first word is ``TSP`` is accepted too: the file is still read as a GTSP and
needs ``GTSP_SETS`` and its sets. Line endings may be CRLF, and a section keyword may end with a colon
(``GTSP_SET_SECTION:``).

Every problem raises :class:`GtspError` with a one-line message ``<file>:<line>: <problem>`` (or
``<file>: <problem>`` where no single line is at fault); no partly built scenario is ever returned.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from core.model.scenario import Scenario, ScenarioError

SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION", "GTSP_SET_SECTION")
EDGE_WEIGHT_TYPES = ("EUC_2D", "ATT", "EXPLICIT")
EDGE_WEIGHT_FORMATS = ("FULL_MATRIX", "LOWER_DIAG_ROW", "UPPER_DIAG_ROW", "LOWER_ROW", "UPPER_ROW")
ACCEPTED_TYPES = ("GTSP", "AGTSP", "TSP")
"""First words of an accepted TYPE (TSP: the GLNS library's files keep their TSPLIB source's TYPE)."""
_KEYWORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

KNOWN_OPTIMA: dict[str, int] = {
    "11eil51": 174,
    "11berlin52": 4040,
    "14st70": 316,
    "16eil76": 209,
    "20rat99": 497,
    "20kroA100": 9711,
    "21eil101": 249,
    "31pr152": 51576,
    "39rat195": 854,
    "40kroA200": 13406,
    "53gil262": 1013,
    "64lin318": 20765,
    "80rd400": 6361,
    "89pcb442": 21657,
}
"""Optimal closed-tour lengths (EUC_2D) of the GTSPLIB instances in shared/instances, by NAME (Fischetti,
Salazar-Gonzalez & Toth 1997)."""


class BestKnown(NamedTuple):
    """A best known closed-tour length (not proven optimal) and where it was published."""

    length: int
    source: str


_GLNS_BEST = (
    "GLNS benchmark best known value (stephenlsmith/glns-cpp "
    "docs/benchmark-2026-09-14/reference.csv @8fb18bf9, the GLNS.jl benchmark spreadsheet; after "
    "Gutin & Karapetyan 2010, Natural Computing 9, and Smith & Imeson 2017, Computers & Operations "
    "Research 87)"
)

BEST_KNOWN: dict[str, BestKnown] = {
    "107att532": BestKnown(13464, _GLNS_BEST),
    "157rat783": BestKnown(3262, _GLNS_BEST),
    "201pr1002": BestKnown(114311, _GLNS_BEST),
    "207si1032": BestKnown(22306, _GLNS_BEST),
    "217vm1084": BestKnown(130704, _GLNS_BEST),
}
"""Best known (not proven optimal) closed-tour lengths of the large GTSPLIB instances in bench/instances, by
GTSPLIB name = file stem (207si1032's file says ``NAME: si1032``). Unlike ``KNOWN_OPTIMA`` a solver may beat
them."""


class GtspError(ScenarioError):
    """A GTSPLIB file cannot be read or is malformed; the one-line message names the file, line and
    problem."""


@dataclass
class _Section:
    """The raw lines of one data section: (line number, whitespace-split tokens) pairs."""

    start: int
    lines: list[tuple[int, list[str]]] = field(default_factory=list)


@dataclass
class _RawFile:
    """A GTSPLIB file split into header entries and data sections, before any validation of content."""

    header: dict[str, tuple[str, int]] = field(default_factory=dict)
    sections: dict[str, _Section] = field(default_factory=dict)


def read_gtsp(path: str | Path) -> Scenario:
    """Read a GTSPLIB file into a scenario.

    Args:
        path: the ``.gtsp`` file.

    Returns:
        A Scenario with N = DIMENSION nodes (index i is the file's node i + 1; ``node_ids`` keeps the 1-based
        ids), K = GTSP_SETS clusters in the order the sets appear (``cluster_ids`` are the set ids),
        ``base_station=None``, ``flight_height_m=0`` and ``name`` = NAME (the file's stem when absent).
        EUC_2D files get ``distance="euc_2d"`` and their coordinates as ``positions``; ATT files get
        ``distance="explicit"`` with the ATT weights (``att_distances``) and their coordinates as
        ``positions``; EXPLICIT files get ``distance="explicit"``, the (N, N) weight matrix, and positions
        from DISPLAY_DATA_SECTION (zeros when the file has none).

    Raises:
        GtspError: the file cannot be read or breaks the format; the message is one line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as e:
        raise GtspError(f"{p}: cannot read ({e.strerror or e})") from None
    return _Reader(p, text).scenario()


class _Reader:
    """Validates one file's text and builds its scenario; every failure raises a located GtspError."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.raw = self._split(text)

    # ----------------------------------------------------------------- errors

    def _error(self, problem: str, line: int | None = None) -> GtspError:
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        return GtspError(f"{where}: {problem}")

    # ----------------------------------------------------------------- pass 1: header and sections

    def _split(self, text: str) -> _RawFile:
        raw = _RawFile()
        current: _Section | None = None
        for lineno, line in enumerate(text.splitlines(), start=1):
            stripped = line.strip()
            if not stripped:
                continue
            before_colon = stripped.split(":", 1)[0].split()
            head = before_colon[0] if before_colon else ""
            is_keyword = ":" in stripped or (bool(_KEYWORD.match(head)) and not _is_float(head))
            if not is_keyword:
                if current is None:
                    raise self._error(
                        f"data line {_clip(stripped)!r} outside any section (a missing section "
                        "keyword such as NODE_COORD_SECTION?)",
                        lineno,
                    )
                current.lines.append((lineno, stripped.split()))
                continue
            key = head.upper()
            if not _KEYWORD.match(key):
                raise self._error(
                    f"malformed line {_clip(stripped)!r} (expected 'KEY : VALUE', a section name or data)",
                    lineno,
                )
            if key == "EOF":
                break
            if key in SECTIONS:
                if ":" in stripped and stripped.split(":", 1)[1].strip():
                    raise self._error(
                        f"unexpected text after {key}: {_clip(stripped.split(':', 1)[1].strip())!r} "
                        "(the data starts on the next line)",
                        lineno,
                    )
                if key in raw.sections:
                    raise self._error(
                        f"{key} appears twice (first at line {raw.sections[key].start})", lineno
                    )
                current = raw.sections[key] = _Section(lineno)
                continue
            if key.endswith("_SECTION"):
                raise self._error(f"unsupported section {key}", lineno)
            if ":" not in stripped:
                raise self._error(
                    f"malformed header line {_clip(stripped)!r} (expected 'KEY : VALUE')", lineno
                )
            current = None
            value = stripped.split(":", 1)[1].strip()
            if key == "COMMENT":
                continue
            if key in raw.header:
                raise self._error(f"{key} appears twice (first at line {raw.header[key][1]})", lineno)
            raw.header[key] = (value, lineno)
        return raw

    # ----------------------------------------------------------------- pass 2: validate and build

    def _header_int(self, key: str) -> int:
        if key not in self.raw.header:
            raise self._error(f"missing {key} in the header")
        value, lineno = self.raw.header[key]
        try:
            n = int(value)
        except ValueError:
            raise self._error(f"{key} must be a positive integer, got {_clip(value)!r}", lineno) from None
        if n < 1:
            raise self._error(f"{key} must be a positive integer, got {n}", lineno)
        return n

    def _section(self, name: str, why: str) -> _Section:
        if name not in self.raw.sections:
            raise self._error(f"missing {name} ({why})")
        return self.raw.sections[name]

    def scenario(self) -> Scenario:
        header = self.raw.header
        if "TYPE" in header and (header["TYPE"][0].split() or [""])[0].upper() not in ACCEPTED_TYPES:
            value, lineno = header["TYPE"]
            raise self._error(f"TYPE is {_clip(value)!r}, expected GTSP", lineno)
        n = self._header_int("DIMENSION")
        num_sets = self._header_int("GTSP_SETS")
        if "EDGE_WEIGHT_TYPE" not in header:
            raise self._error("missing EDGE_WEIGHT_TYPE in the header")
        weight_type, weight_line = header["EDGE_WEIGHT_TYPE"]
        weight_type = weight_type.upper()
        if weight_type not in EDGE_WEIGHT_TYPES:
            raise self._error(
                f"unsupported EDGE_WEIGHT_TYPE {weight_type!r} (supported: {', '.join(EDGE_WEIGHT_TYPES)})",
                weight_line,
            )

        explicit: np.ndarray | None = None
        if weight_type in ("EUC_2D", "ATT"):
            self._section("NODE_COORD_SECTION", f"EDGE_WEIGHT_TYPE is {weight_type}")
            positions = self._coordinates("NODE_COORD_SECTION", n)
            if weight_type == "ATT":
                explicit = att_distances(positions)
        else:
            explicit = self._edge_weights(n)
            drawn = [k for k in ("DISPLAY_DATA_SECTION", "NODE_COORD_SECTION") if k in self.raw.sections]
            positions = self._coordinates(drawn[0], n) if drawn else np.zeros((n, 2))
        cluster, set_ids = self._sets(n, num_sets)

        name = header.get("NAME", (self.path.stem, 0))[0] or self.path.stem
        try:
            return Scenario(
                positions=positions,
                cluster=cluster,
                node_ids=np.arange(1, n + 1),
                cluster_ids=np.asarray(set_ids),
                base_station=None,
                flight_height_m=0.0,
                distance="euc_2d" if explicit is None else "explicit",
                explicit_distances=explicit,
                name=name,
            )
        except ScenarioError as e:
            raise self._error(str(e)) from None

    def _coordinates(self, name: str, n: int) -> np.ndarray:
        """(N, 2) coordinates of a NODE_COORD_SECTION or DISPLAY_DATA_SECTION: one ``id x y`` line per
        node."""
        section = self.raw.sections[name]
        for lineno, tokens in section.lines:
            if len(tokens) != 3:
                hint = " (a missing GTSP_SET_SECTION keyword?)" if tokens[-1] == "-1" else ""
                raise self._error(f"{name} line must be 'id x y', got {len(tokens)} fields{hint}", lineno)
        if len(section.lines) != n:
            raise self._error(
                f"DIMENSION is {n} but {name} has {len(section.lines)} node lines", section.start
            )
        out = np.zeros((n, 2))
        seen = np.zeros(n, dtype=bool)
        for lineno, tokens in section.lines:
            node = self._node_id(tokens[0], n, lineno, name)
            if seen[node - 1]:
                raise self._error(f"node {node} appears twice in {name}", lineno)
            for axis, token in enumerate(tokens[1:]):
                try:
                    v = float(token)
                except ValueError:
                    raise self._error(
                        f"node {node} has a non-numeric coordinate {_clip(token)!r}", lineno
                    ) from None
                if not math.isfinite(v):
                    raise self._error(f"node {node} has a non-finite coordinate {token!r}", lineno)
                out[node - 1, axis] = v
            seen[node - 1] = True
        return out

    def _edge_weights(self, n: int) -> np.ndarray:
        """(N, N) matrix of an EDGE_WEIGHT_SECTION in the header's EDGE_WEIGHT_FORMAT."""
        header = self.raw.header
        if "EDGE_WEIGHT_FORMAT" not in header:
            raise self._error("missing EDGE_WEIGHT_FORMAT in the header (EDGE_WEIGHT_TYPE is EXPLICIT)")
        fmt, fmt_line = header["EDGE_WEIGHT_FORMAT"]
        fmt = fmt.upper()
        if fmt not in EDGE_WEIGHT_FORMATS:
            raise self._error(
                f"unsupported EDGE_WEIGHT_FORMAT {fmt!r} (supported: {', '.join(EDGE_WEIGHT_FORMATS)})",
                fmt_line,
            )
        section = self._section("EDGE_WEIGHT_SECTION", "EDGE_WEIGHT_TYPE is EXPLICIT")
        values: list[float] = []
        for lineno, tokens in section.lines:
            for token in tokens:
                try:
                    v = float(token)
                except ValueError:
                    raise self._error(f"non-numeric edge weight {_clip(token)!r}", lineno) from None
                if not math.isfinite(v) or v < 0:
                    raise self._error(f"edge weight {token!r} is not a finite number >= 0", lineno)
                values.append(v)
        rows, cols = _weight_positions(fmt, n)
        if len(values) != len(rows):
            raise self._error(
                f"EDGE_WEIGHT_SECTION has {len(values)} weights but {fmt} with DIMENSION {n} "
                f"needs {len(rows)}",
                section.start,
            )
        out = np.zeros((n, n))
        out[rows, cols] = values
        if fmt != "FULL_MATRIX":
            out[cols, rows] = values
        return out

    def _sets(self, n: int, num_sets: int) -> tuple[np.ndarray, list[int]]:
        """(N,) cluster index of every node and the K set ids, from GTSP_SET_SECTION."""
        section = self._section("GTSP_SET_SECTION", "every GTSP file lists its sets")
        cluster = np.full(n, -1, dtype=np.int64)
        set_ids: list[int] = []
        set_lines: dict[int, int] = {}
        current: int | None = None
        current_line = section.start
        current_size = 0
        for lineno, tokens in section.lines:
            for token in tokens:
                try:
                    v = int(token)
                except ValueError:
                    raise self._error(
                        f"GTSP_SET_SECTION entry {_clip(token)!r} is not an integer", lineno
                    ) from None
                if current is None:
                    if v < 1:
                        raise self._error(f"set id {v} must be a positive integer", lineno)
                    if v in set_lines:
                        raise self._error(f"set {v} appears twice (first at line {set_lines[v]})", lineno)
                    current, current_line, current_size = v, lineno, 0
                    set_lines[v] = lineno
                    set_ids.append(v)
                    continue
                if v == -1:
                    if current_size == 0:
                        raise self._error(f"set {current} is empty", current_line)
                    current = None
                    continue
                if not 1 <= v <= n:
                    raise self._error(f"node {v} of set {current} is out of range 1..{n}", lineno)
                if cluster[v - 1] >= 0:
                    other = set_ids[cluster[v - 1]]
                    raise self._error(f"node {v} is in two sets ({other} and {current})", lineno)
                cluster[v - 1] = len(set_ids) - 1
                current_size += 1
        if current is not None:
            raise self._error(f"set {current} is not terminated by -1", current_line)
        if len(set_ids) != num_sets:
            raise self._error(
                f"GTSP_SETS is {num_sets} but GTSP_SET_SECTION has {len(set_ids)} sets", section.start
            )
        if np.any(cluster < 0):
            missing = np.flatnonzero(cluster < 0) + 1
            more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
            raise self._error(f"node {int(missing[0])}{more} is in no set", section.start)
        return cluster, set_ids

    def _node_id(self, token: str, n: int, lineno: int, where: str) -> int:
        try:
            node = int(token)
        except ValueError:
            raise self._error(f"{where} node id {_clip(token)!r} is not an integer", lineno) from None
        if not 1 <= node <= n:
            raise self._error(f"node id {node} is out of range 1..{n}", lineno)
        return node


def att_distances(positions: np.ndarray) -> np.ndarray:
    """(N, N) TSPLIB ``ATT`` (pseudo-Euclidean) distances between (N, 2) coordinates: r = sqrt((dx^2 +
    dy^2) / 10), t = nint(r), d = t + 1 if t < r else t (TSPLIB95's documentation; in effect ceil(r))."""
    xy = np.asarray(positions, dtype=float)
    delta = xy[:, None, :] - xy[None, :, :]
    r = np.sqrt((delta**2).sum(axis=-1) / 10.0)
    t = np.floor(r + 0.5)
    return np.where(t < r, t + 1.0, t)


def _weight_positions(fmt: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices, in file order, of the weights an EDGE_WEIGHT_FORMAT lists for N nodes."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel(), j.ravel()
    keep = {
        "FULL_MATRIX": np.ones_like(i, dtype=bool),
        "LOWER_DIAG_ROW": j <= i,
        "UPPER_DIAG_ROW": j >= i,
        "LOWER_ROW": j < i,
        "UPPER_ROW": j > i,
    }[fmt]
    return i[keep], j[keep]


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _clip(text: str, limit: int = 40) -> str:
    """A token or line shortened for a one-line message."""
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
