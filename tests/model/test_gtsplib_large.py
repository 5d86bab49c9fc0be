"""The large GTSPLIB instances in bench/instances (500-1,100 nodes), the ATT distance and the published
207si1032 header."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from core.model.gtsplib import BEST_KNOWN, KNOWN_OPTIMA, GtspError, att_distances, read_gtsp
from core.model.scenario import ScenarioError

LARGE = Path(__file__).resolve().parents[2] / "bench" / "instances"

# file stem: (GTSP_SETS, DIMENSION, distance kind)
SIZES = {
    "107att532": (107, 532, "explicit"),
    "157rat783": (157, 783, "euc_2d"),
    "201pr1002": (201, 1002, "euc_2d"),
    "207si1032": (207, 1032, "explicit"),
    "217vm1084": (217, 1084, "euc_2d"),
}


@pytest.fixture(scope="module")
def large():
    """Each instance read once for the module."""
    cache = {}

    def read(stem: str):
        if stem not in cache:
            cache[stem] = read_gtsp(LARGE / f"{stem}.gtsp")
        return cache[stem]

    return read


def _sums() -> dict[str, str]:
    lines = (LARGE / "SHA256SUMS").read_text().splitlines()
    return {name: digest for digest, name in (line.split() for line in lines if line.strip())}


# ----------------------------------------------------------------- the five files


@pytest.mark.parametrize("stem", sorted(SIZES))
def test_each_large_instance_loads_with_its_sizes(large, stem: str) -> None:
    s = large(stem)
    k, n, kind = SIZES[stem]
    assert (s.num_clusters, s.num_sensors) == (k, n)
    assert s.distance == kind and not s.has_base
    assert s.cluster_sizes.sum() == n and s.cluster_sizes.min() >= 1
    np.testing.assert_array_equal(s.cluster_ids, np.arange(1, k + 1))
    assert stem in BEST_KNOWN and stem not in KNOWN_OPTIMA
    assert BEST_KNOWN[stem].length > 0 and "glns-cpp" in BEST_KNOWN[stem].source


@pytest.mark.parametrize("stem", sorted(SIZES))
def test_each_large_file_matches_its_sha256sums_line(stem: str) -> None:
    digest = hashlib.sha256((LARGE / f"{stem}.gtsp").read_bytes()).hexdigest()
    assert _sums()[f"{stem}.gtsp"] == digest


def test_sha256sums_lists_exactly_the_five_files() -> None:
    assert sorted(_sums()) == sorted(f"{stem}.gtsp" for stem in SIZES)
    assert sorted(p.stem for p in LARGE.glob("*.gtsp")) == sorted(SIZES)


def test_att532_distances_are_tsplib_att_on_the_coordinates(large) -> None:
    s = large("107att532")
    xy = s.positions.astype(np.int64)
    # the file's lines "1 7810 6053", "2 7798 5709" and "532 5469 10"
    np.testing.assert_array_equal(xy[[0, 1, 531]], [[7810, 6053], [7798, 5709], [5469, 10]])
    # TSPLIB's ATT, in effect ceil(sqrt(q / 10)): the least d with 10 d^2 >= q, in integers.
    delta = xy[:, None, :] - xy[None, :, :]
    q = (delta**2).sum(axis=-1)
    d = np.ceil(np.sqrt(q / 10.0)).astype(np.int64)
    off = q > 0
    assert np.all(10 * d**2 >= q) and np.all(10 * (d[off] - 1) ** 2 < q[off])
    np.testing.assert_array_equal(s.explicit_distances, d)
    np.testing.assert_array_equal(s.distance_matrix[:532, :532], d)


def test_att532_clusters_are_the_files_sets(large) -> None:
    s = large("107att532")
    text = (LARGE / "107att532.gtsp").read_text().split("GTSP_SET_SECTION", 1)[1]
    lines = [line.split() for line in text.splitlines() if line.strip() and line.strip() != "EOF"]
    assert len(lines) == 107
    for k, tokens in enumerate(lines):
        assert int(tokens[0]) == k + 1 and tokens[-1] == "-1"
        np.testing.assert_array_equal(s.node_ids[s.members[k]], [int(t) for t in tokens[1:-1]])


def test_si1032_is_read_from_its_published_header(large) -> None:
    raw = (LARGE / "207si1032.gtsp").read_bytes()
    assert b"TYPE: TSP (M.~Hofmeister)\r\n" in raw and b"GTSP_SET_SECTION:\r\n" in raw
    s = large("207si1032")
    assert s.name == "si1032"  # the file's NAME; BEST_KNOWN goes by the GTSPLIB name (the stem)
    m = s.explicit_distances
    np.testing.assert_array_equal(m, m.T)
    np.testing.assert_array_equal(np.diag(m), 0)
    np.testing.assert_array_equal(m[0, :5], [0, 86, 107, 115, 115])  # the file's first weights
    np.testing.assert_array_equal(s.node_ids[s.members[206]], [376, 377, 378, 413])  # "207 376 ... -1"


# ----------------------------------------------------------------- ATT by hand

ATT = """NAME : att
TYPE : GTSP
DIMENSION : 4
GTSP_SETS : 2
EDGE_WEIGHT_TYPE : ATT
NODE_COORD_SECTION
1 0 0
2 10 0
3 3 4
4 30 10
GTSP_SET_SECTION
1 1 2 -1
2 3 4 -1
EOF
"""


def test_att_distance_of_a_pair_by_hand(tmp_path: Path) -> None:
    path = tmp_path / "att.gtsp"
    path.write_text(ATT)
    s = read_gtsp(path)
    assert s.distance == "explicit"
    np.testing.assert_array_equal(s.positions, [[0, 0], [10, 0], [3, 4], [30, 10]])
    # 1-2: r = sqrt(100 / 10) = 3.162, nint 3 < r -> 4 (EUC_2D would say 10)
    # 1-3: r = sqrt(25 / 10) = 1.581, nint 2 >= r -> 2
    # 1-4: r = sqrt(1000 / 10) = 10 exactly -> 10
    np.testing.assert_array_equal(s.distance_matrix[0, 1:4], [4, 2, 10])
    # att532 nodes 1 (7810 6053) and 3 (7264 5575): q = 546^2 + 478^2 = 526600, r = sqrt(52660) = 229.48
    # nint 229 < r -> 230; nodes 1 and 2 (7798 5709): q = 118480, r = 108.85, nint 109 >= r -> 109
    assert att_distances(np.array([[7810, 6053], [7264, 5575], [7798, 5709]]))[0, 1:].tolist() == [230, 109]
    assert math.isclose(math.sqrt(526600 / 10), 229.4777, abs_tol=1e-4)


@pytest.mark.parametrize(
    "old, new, words, line",
    [
        (
            "NODE_COORD_SECTION\n1 0 0\n2 10 0\n3 3 4\n4 30 10\n",
            "",
            "missing NODE_COORD_SECTION (EDGE_WEIGHT_TYPE is ATT)",
            None,
        ),
        ("3 3 4\n", "3 3\n", "NODE_COORD_SECTION line must be 'id x y', got 2 fields", 9),
        ("4 30 10\n", "", "DIMENSION is 4 but NODE_COORD_SECTION has 3 node lines", 6),
    ],
    ids=["no coordinate section", "a coordinate missing", "a node missing"],
)
def test_att_file_without_coordinates_gives_a_one_line_error(
    tmp_path: Path, old: str, new: str, words: str, line: int | None
) -> None:
    path = tmp_path / "bad.gtsp"
    path.write_text(ATT.replace(old, new))
    with pytest.raises(GtspError) as info:
        read_gtsp(path)
    message = str(info.value)
    assert words in message and "\n" not in message
    assert message.startswith(f"{path}:{line}: " if line is not None else f"{path}: ")
    assert isinstance(info.value, ScenarioError)


# ----------------------------------------------------------------- header freedom


def test_crlf_tsp_type_and_section_colon_are_accepted(tmp_path: Path) -> None:
    text = ATT.replace("TYPE : GTSP", "TYPE: TSP (someone)").replace("GTSP_SET_SECTION", "GTSP_SET_SECTION:")
    path = tmp_path / "crlf.gtsp"
    path.write_bytes(text.replace("\n", "\r\n").encode())
    s = read_gtsp(path)
    np.testing.assert_array_equal(s.cluster, [0, 0, 1, 1])
    np.testing.assert_array_equal(s.distance_matrix[0, 1:4], [4, 2, 10])


def test_text_after_a_section_keyword_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.gtsp"
    path.write_text(ATT.replace("GTSP_SET_SECTION\n", "GTSP_SET_SECTION : 1 1 2 -1\n"))
    with pytest.raises(GtspError, match=rf"^{path}:11: unexpected text after GTSP_SET_SECTION: '1 1 2 -1'"):
        read_gtsp(path)


def test_a_tsp_type_still_needs_its_sets(tmp_path: Path) -> None:
    path = tmp_path / "plain.gtsp"
    path.write_text(ATT.replace("TYPE : GTSP", "TYPE : TSP").replace("GTSP_SETS : 2\n", ""))
    with pytest.raises(GtspError, match=rf"^{path}: missing GTSP_SETS in the header$"):
        read_gtsp(path)
