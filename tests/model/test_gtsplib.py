"""The GTSPLIB reader: the shared benchmark instances, their optimal tours, explicit weights, every error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.model.gtsplib import KNOWN_OPTIMA, GtspError, read_gtsp
from core.model.scenario import Scenario, ScenarioError

INSTANCES = Path(__file__).resolve().parents[3] / "shared" / "instances"

# name: (DIMENSION, GTSP_SETS), from shared/instances/README.md
SIZES = {
    "11eil51": (51, 11),
    "11berlin52": (52, 11),
    "14st70": (70, 14),
    "16eil76": (76, 16),
    "20rat99": (99, 20),
    "20kroA100": (100, 20),
    "21eil101": (101, 21),
    "31pr152": (152, 31),
    "39rat195": (195, 39),
    "40kroA200": (200, 40),
    "53gil262": (262, 53),
    "64lin318": (318, 64),
    "80rd400": (400, 80),
    "89pcb442": (442, 89),
}


@pytest.fixture(scope="module")
def instances() -> Path:
    if not INSTANCES.is_dir():
        pytest.skip(f"shared GTSPLIB instances not found at {INSTANCES} (expected shared/ beside the repo)")
    return INSTANCES


def read_solution(path: Path, scenario: Scenario) -> tuple[int, np.ndarray, np.ndarray]:
    """(stated cost, heads (K,), order (K,)) of a solutions/*.solution.txt file (sets, cost, 1-based ids)."""
    values = [int(v) for v in path.read_text().split()]
    num_sets, cost, ids = values[0], values[1], np.array(values[2:])
    assert len(ids) == num_sets == scenario.num_clusters
    nodes = ids - 1
    heads = np.full(scenario.num_clusters, -1)
    heads[scenario.cluster[nodes]] = nodes
    assert np.all(heads >= 0), "the solution visits some set twice"
    return cost, heads, scenario.cluster[nodes]


# ----------------------------------------------------------------- the shared instances


@pytest.mark.parametrize("name", sorted(SIZES))
def test_reads_every_shared_instance(instances: Path, name: str) -> None:
    s = read_gtsp(instances / f"{name}.gtsp")
    n, k = SIZES[name]
    assert s.name == name
    assert (s.num_sensors, s.num_clusters) == (n, k)
    assert s.distance == "euc_2d" and not s.has_base and s.flight_height_m == 0
    np.testing.assert_array_equal(s.node_ids, np.arange(1, n + 1))
    np.testing.assert_array_equal(s.cluster_ids, np.arange(1, k + 1))
    assert s.cluster_sizes.sum() == n and s.cluster_sizes.min() >= 1
    assert name in KNOWN_OPTIMA


def test_all_fourteen_instances_are_there(instances: Path) -> None:
    assert sorted(p.stem for p in instances.glob("*.gtsp")) == sorted(SIZES)


def test_sets_and_coordinates_match_the_file(instances: Path) -> None:
    s = read_gtsp(instances / "11eil51.gtsp")
    # "1 37 52" and "51 30 40"; set 1 is "19 40 41", set 3 is "24 43".
    np.testing.assert_array_equal(s.positions[0], [37, 52])
    np.testing.assert_array_equal(s.positions[50], [30, 40])
    np.testing.assert_array_equal(s.node_ids[s.members[0]], [19, 40, 41])
    np.testing.assert_array_equal(s.node_ids[s.members[2]], [24, 43])


@pytest.mark.parametrize("name", ["11eil51", "11berlin52", "31pr152"])
def test_optimal_tours_evaluate_to_the_stated_optimum(instances: Path, name: str) -> None:
    s = read_gtsp(instances / f"{name}.gtsp")
    cost, heads, order = read_solution(instances / "solutions" / f"{name}.solution.txt", s)
    assert cost == KNOWN_OPTIMA[name]
    assert s.tour_length(heads, order) == cost
    # The cycle has no start: rotating or reversing the order leaves the length unchanged.
    assert s.tour_length(heads, np.roll(order, 3)) == cost
    assert s.tour_length(heads, order[::-1]) == cost


def test_euc_2d_rounding_is_what_makes_the_optimum(instances: Path) -> None:
    s = read_gtsp(instances / "11eil51.gtsp")
    _, heads, order = read_solution(instances / "solutions" / "11eil51.solution.txt", s)
    seq = np.append(heads[order], heads[order[0]])
    float_length = np.linalg.norm(np.diff(s.positions[seq], axis=0), axis=1).sum()
    assert float_length == pytest.approx(175.13, abs=0.01)
    assert s.tour_length(heads, order) == 174


# ----------------------------------------------------------------- explicit weights


def _explicit_text(matrix: np.ndarray, fmt: str, sets: list[list[int]], per_line: int = 7) -> str:
    n = len(matrix)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    keep = {
        "FULL_MATRIX": np.ones((n, n), bool),
        "LOWER_DIAG_ROW": j <= i,
        "UPPER_DIAG_ROW": j >= i,
        "LOWER_ROW": j < i,
        "UPPER_ROW": j > i,
    }[fmt]
    values = [str(int(v)) for v in matrix[keep]]
    body = "\n".join(" ".join(values[a : a + per_line]) for a in range(0, len(values), per_line))
    set_lines = "\n".join(
        f"{k + 1} " + " ".join(str(v) for v in nodes) + " -1" for k, nodes in enumerate(sets)
    )
    return (
        f"NAME : explicit\nTYPE : GTSP\nDIMENSION : {n}\nGTSP_SETS : {len(sets)}\n"
        f"EDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : {fmt}\nEDGE_WEIGHT_SECTION\n{body}\n"
        f"GTSP_SET_SECTION\n{set_lines}\nEOF\n"
    )


@pytest.mark.parametrize("fmt", ["FULL_MATRIX", "LOWER_DIAG_ROW", "UPPER_DIAG_ROW", "LOWER_ROW", "UPPER_ROW"])
def test_explicit_copy_of_11eil51_keeps_the_optimum(instances: Path, tmp_path: Path, fmt: str) -> None:
    euc = read_gtsp(instances / "11eil51.gtsp")
    matrix = euc.distance_matrix[:-1, :-1]
    path = tmp_path / "explicit.gtsp"
    path.write_text(_explicit_text(matrix, fmt, [list(euc.node_ids[m]) for m in euc.members]))
    s = read_gtsp(path)
    assert s.distance == "explicit"
    np.testing.assert_array_equal(s.explicit_distances, matrix)
    np.testing.assert_array_equal(s.cluster, euc.cluster)
    _, heads, order = read_solution(instances / "solutions" / "11eil51.solution.txt", s)
    assert s.tour_length(heads, order) == 174


def test_full_matrix_may_be_asymmetric(tmp_path: Path) -> None:
    m = np.array([[0, 1, 2, 3], [5, 0, 6, 7], [8, 9, 0, 4], [2, 2, 2, 0]])
    path = tmp_path / "asym.gtsp"
    path.write_text(_explicit_text(m, "FULL_MATRIX", [[1, 2], [3, 4]], per_line=3))
    s = read_gtsp(path)
    np.testing.assert_array_equal(s.explicit_distances, m)
    np.testing.assert_array_equal(s.positions, np.zeros((4, 2)))


# ----------------------------------------------------------------- layout freedom

VALID = """NAME : tiny
COMMENT : six nodes, three sets
TYPE : GTSP
DIMENSION : 6
GTSP_SETS : 3
EDGE_WEIGHT_TYPE : EUC_2D
NODE_COORD_SECTION
1 0 0
2 3 4
3 10 0
4 10 10
5 0 10
6 5 5
GTSP_SET_SECTION
1 1 2 -1
2 3 4 -1
3 5 6 -1
EOF
"""


def test_sets_may_wrap_across_lines_and_eof_is_optional(tmp_path: Path) -> None:
    text = VALID.replace("1 1 2 -1\n2 3 4 -1\n3 5 6 -1\nEOF\n", "1 1\n2 -1 2\n3 4\n-1 3 5 6 -1\n")
    text = text.replace("DIMENSION : 6", "DIMENSION: 6").replace("GTSP_SETS : 3", "GTSP_SETS :3")
    path = tmp_path / "wrapped.gtsp"
    path.write_text(text)
    s = read_gtsp(path)
    np.testing.assert_array_equal(s.cluster, [0, 0, 1, 1, 2, 2])
    assert s.name == "tiny"
    np.testing.assert_array_equal(s.distance_matrix[0, 1:6], [5, 10, 14, 10, 7])  # floor(d + 0.5)


def test_set_ids_and_order_come_from_the_file(tmp_path: Path) -> None:
    path = tmp_path / "ids.gtsp"
    path.write_text(VALID.replace("1 1 2 -1\n2 3 4 -1\n3 5 6 -1", "30 5 6 -1\n10 1 2 -1\n20 4 3 -1"))
    s = read_gtsp(path)
    np.testing.assert_array_equal(s.cluster_ids, [30, 10, 20])
    np.testing.assert_array_equal(s.cluster, [1, 1, 2, 2, 0, 0])


# ----------------------------------------------------------------- errors

COORDS_LINE = 8  # line of "1 0 0" in VALID
SETS_LINE = 14  # line of "GTSP_SET_SECTION" in VALID

ERRORS = {
    # case: (replace this, with this, words the message must contain, line it must name or None)
    "missing coordinate keyword": (
        "NODE_COORD_SECTION\n",
        "",
        "outside any section (a missing section keyword such as NODE_COORD_SECTION?)",
        COORDS_LINE - 1,
    ),
    "missing set keyword": (
        "GTSP_SET_SECTION\n",
        "",
        "got 4 fields (a missing GTSP_SET_SECTION keyword?)",
        SETS_LINE,
    ),
    "no coordinate section at all": (
        "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 10 0\n4 10 10\n5 0 10\n6 5 5\n",
        "",
        "missing NODE_COORD_SECTION (EDGE_WEIGHT_TYPE is EUC_2D)",
        None,
    ),
    "no set section at all": (
        "GTSP_SET_SECTION\n1 1 2 -1\n2 3 4 -1\n3 5 6 -1\n",
        "",
        "missing GTSP_SET_SECTION",
        None,
    ),
    "missing DIMENSION": ("DIMENSION : 6\n", "", "missing DIMENSION", None),
    "DIMENSION not a number": ("DIMENSION : 6", "DIMENSION : six", "DIMENSION must be a positive integer", 4),
    "header line without colon": ("DIMENSION : 6", "DIMENSION 6", "malformed header line", 4),
    "DIMENSION too large": (
        "DIMENSION : 6",
        "DIMENSION : 7",
        "DIMENSION is 7 but NODE_COORD_SECTION has 6",
        7,
    ),
    "DIMENSION too small": (
        "DIMENSION : 6",
        "DIMENSION : 5",
        "DIMENSION is 5 but NODE_COORD_SECTION has 6",
        7,
    ),
    "coordinate line too short": ("2 3 4\n", "2 3\n", "'id x y'", COORDS_LINE + 1),
    "non-numeric coordinate": ("2 3 4\n", "2 3 abc\n", "non-numeric coordinate 'abc'", COORDS_LINE + 1),
    "NaN coordinate": ("2 3 4\n", "2 nan 4\n", "non-finite coordinate 'nan'", COORDS_LINE + 1),
    "infinite coordinate": ("3 10 0\n", "3 10 -inf\n", "non-finite coordinate '-inf'", COORDS_LINE + 2),
    "coordinate node id out of range": (
        "6 5 5\n",
        "9 5 5\n",
        "node id 9 is out of range 1..6",
        COORDS_LINE + 5,
    ),
    "coordinate node twice": ("6 5 5\n", "5 5 5\n", "node 5 appears twice", COORDS_LINE + 5),
    "node in two sets": ("2 3 4 -1", "2 3 4 1 -1", "node 1 is in two sets (1 and 2)", SETS_LINE + 2),
    "node in no set": ("3 5 6 -1", "3 5 -1", "node 6 is in no set", SETS_LINE),
    "set node out of range": (
        "3 5 6 -1",
        "3 5 6 7 -1",
        "node 7 of set 3 is out of range 1..6",
        SETS_LINE + 3,
    ),
    "empty set": ("2 3 4 -1\n3 5 6 -1", "2 -1\n3 3 4 5 6 -1", "set 2 is empty", SETS_LINE + 2),
    "unterminated set": ("3 5 6 -1", "3 5 6", "set 3 is not terminated by -1", SETS_LINE + 3),
    "set entry not an integer": ("3 5 6 -1", "3 5 x6 -1", "'x6' is not an integer", SETS_LINE + 3),
    "too few sets": (
        "GTSP_SETS : 3",
        "GTSP_SETS : 4",
        "GTSP_SETS is 4 but GTSP_SET_SECTION has 3 sets",
        SETS_LINE,
    ),
    "too many sets": (
        "GTSP_SETS : 3",
        "GTSP_SETS : 2",
        "GTSP_SETS is 2 but GTSP_SET_SECTION has 3 sets",
        SETS_LINE,
    ),
    "set id twice": ("3 5 6 -1", "1 5 6 -1", "set 1 appears twice", SETS_LINE + 3),
    "unsupported weight type": ("EUC_2D", "GEO", "unsupported EDGE_WEIGHT_TYPE 'GEO'", 6),
    "missing weight type": ("EDGE_WEIGHT_TYPE : EUC_2D\n", "", "missing EDGE_WEIGHT_TYPE", None),
    "not a GTSP file": ("TYPE : GTSP", "TYPE : CVRP", "TYPE is 'CVRP', expected GTSP", 3),
    "unknown section": ("GTSP_SET_SECTION", "DEPOT_SECTION", "unsupported section DEPOT_SECTION", SETS_LINE),
    "section twice": (
        "GTSP_SET_SECTION",
        "NODE_COORD_SECTION",
        "NODE_COORD_SECTION appears twice",
        SETS_LINE,
    ),
    "only one set": ("GTSP_SETS : 3", "GTSP_SETS : 1", "at least 2 clusters", None),
}


@pytest.mark.parametrize("case", sorted(ERRORS))
def test_malformed_file_raises_one_line_located_error(tmp_path: Path, case: str) -> None:
    old, new, words, line = ERRORS[case]
    if case == "only one set":
        text = VALID.replace(old, new).replace("1 1 2 -1\n2 3 4 -1\n3 5 6 -1", "1 1 2 3 4 5 6 -1")
    else:
        assert old in VALID
        text = VALID.replace(old, new, 1)
    path = tmp_path / "bad.gtsp"
    path.write_text(text)
    with pytest.raises(GtspError) as info:
        read_gtsp(path)
    message = str(info.value)
    assert words in message
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}: " if line is not None else f"{path}: ")
    assert isinstance(info.value, ScenarioError)


EXPLICIT_ERRORS = {
    "too few weights": (
        "0 1 2 3 1 0 4 5",
        "EDGE_WEIGHT_SECTION has 15 weights but FULL_MATRIX with DIMENSION 4 needs 16",
    ),
    "non-numeric weight": ("0 1 2 3 1 0 4 5 2 4 0 6 3 5 6 zero", "non-numeric edge weight 'zero'"),
    "negative weight": ("0 1 2 3 1 0 4 5 2 4 0 6 3 5 6 -1", "edge weight '-1' is not a finite number >= 0"),
}


@pytest.mark.parametrize("case", sorted(EXPLICIT_ERRORS))
def test_malformed_edge_weights_raise(tmp_path: Path, case: str) -> None:
    weights, words = EXPLICIT_ERRORS[case]
    if case == "too few weights":
        weights = "0 1 2 3 1 0 4 5\n2 4 0 6 3 5 6"
    path = tmp_path / "bad.gtsp"
    path.write_text(
        "NAME : e\nTYPE : GTSP\nDIMENSION : 4\nGTSP_SETS : 2\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
        f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{weights}\n"
        "GTSP_SET_SECTION\n1 1 2 -1\n2 3 4 -1\n"
    )
    with pytest.raises(GtspError, match=words.replace("(", r"\(")) as info:
        read_gtsp(path)
    assert "\n" not in str(info.value)


def test_unsupported_edge_weight_format(tmp_path: Path) -> None:
    path = tmp_path / "bad.gtsp"
    path.write_text(
        "NAME : e\nDIMENSION : 2\nGTSP_SETS : 2\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
        "EDGE_WEIGHT_FORMAT : UPPER_COL\nEDGE_WEIGHT_SECTION\n3\nGTSP_SET_SECTION\n1 1 -1\n2 2 -1\n"
    )
    with pytest.raises(GtspError, match=rf"^{path}:5: unsupported EDGE_WEIGHT_FORMAT 'UPPER_COL'"):
        read_gtsp(path)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.gtsp"
    with pytest.raises(GtspError, match=rf"^{path}: cannot read"):
        read_gtsp(path)
