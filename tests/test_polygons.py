"""The general polygon entry point and the ``python -m sb3_span.envs.stability check`` CLI."""

import json
import subprocess
import sys

import pytest

from sb3_span.envs.polygons import check_structure, parse_polygon, parse_structure, polygon_contacts

TABLE = [[-5, -1], [0, -1], [0, 0], [-5, 0]]


def box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def test_contacts_are_collinear_opposite_overlapping_edges():
    _, polys = parse_structure(
        {
            "blocks": [
                {"vertices": TABLE, "support": "ground"},
                {"vertices": box(-0.7, 0, 0.3, 0.2), "support": "free"},
                {"vertices": box(0.5, 0, 1.5, 0.2), "support": "free"},
            ]
        }
    )
    contacts = polygon_contacts(polys)
    assert len(contacts) == 1  # the third box only touches the table's corner line extension: no overlap
    i, j, p0, p1, n = contacts[0]
    assert (i, j) == (0, 1)
    assert sorted([p0[0], p1[0]]) == pytest.approx([-0.7, 0.0]) and n == pytest.approx([0, 1])


def test_order_of_the_json_list_does_not_matter():
    a = {"blocks": [{"vertices": box(-0.7, 0, 0.3, 0.2), "support": "free"}, {"vertices": TABLE, "support": "ground"}]}
    b = {"blocks": [{"vertices": box(-0.3, 0, 0.7, 0.2), "support": "free"}, {"vertices": TABLE, "support": "ground"}]}
    assert check_structure(a)["stable"] is True
    assert check_structure(b)["stable"] is False
    assert check_structure(b)["moving_blocks"] == [0]


def test_clockwise_polygons_are_accepted():
    cw = box(-0.7, 0, 0.3, 0.2)[::-1]
    assert check_structure({"blocks": [{"vertices": TABLE, "support": "ground"}, {"vertices": cw}]})["stable"]


@pytest.mark.parametrize(
    "data,match",
    [
        ([], "must be a JSON object"),
        ({"blocks": []}, "'blocks' must be a non-empty list"),
        ({"blocks": [{"vertices": [[0, 0], [1, 0]]}]}, "at least 3 vertices, got 2"),
        ({"blocks": [{"vertices": [[0, 0], [1, 0], [2, 0]]}]}, "zero area"),
        ({"blocks": [{"vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}, "self-intersecting"),
        ({"blocks": [{"vertices": [[0, 0], [1, 0], [1, 0], [0, 1]]}]}, "zero-length edge"),
        ({"blocks": [{"vertices": [[0, 0], [1, "a"], [0, 1]]}]}, "number pairs"),
        ({"blocks": [{"vertices": box(0, 0, 1, 1), "support": "floating"}]}, "support 'floating' is not allowed"),
        ({"blocks": [{"vertices": box(0, 0, 1, 1), "mass": -2}]}, "mass -2"),
        ({"blocks": [{"vertices": box(0, 0, 1, 1)}], "mu": -0.5}, "mu=-0.5"),
        ({"blocks": [{"vertices": box(0, 0, 1, 1)}], "kernel": 1}, "kernel=1"),
        ({"blocks": [{"vertices": box(0, 0, 1, 1)}], "friction": 1}, "unknown structure keys"),
        ({"blocks": [{"corners": box(0, 0, 1, 1)}]}, "must be an object with 'vertices'"),
    ],
)
def test_bad_structures(data, match):
    with pytest.raises(ValueError, match=match):
        check_structure(data)


def test_parse_polygon_orients_counter_clockwise():
    v = parse_polygon(box(0, 0, 1, 1)[::-1], "x")
    assert v.tolist() == box(0, 0, 1, 1)[::-1][::-1]


def run_cli(*args, stdin=None):
    return subprocess.run(
        [sys.executable, "-m", "sb3_span.envs.stability", *args], capture_output=True, text=True, input=stdin, timeout=60
    )


def test_cli_prints_one_json_line_per_structure(tmp_path):
    stable = {"blocks": [{"vertices": TABLE, "support": "ground"}, {"vertices": box(-0.7, 0, 0.3, 0.2)}]}
    tipping = {"blocks": [{"vertices": TABLE, "support": "ground"}, {"vertices": box(-0.3, 0, 0.7, 0.2)}]}
    f = tmp_path / "s.json"
    f.write_text(json.dumps([stable, tipping]))
    out = run_cli("check", str(f))
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert [line["stable"] for line in lines] == [True, False]
    single = run_cli("check", "-", "--margin", stdin=json.dumps(stable))
    assert json.loads(single.stdout)["margin"] > 0


@pytest.mark.parametrize(
    "content,match",
    [
        ("{not json", "is not valid JSON"),
        (json.dumps({"blocks": [{"vertices": [[0, 0], [1, 0]]}]}), "at least 3 vertices"),
    ],
)
def test_cli_bad_input_exits_nonzero_without_traceback(tmp_path, content, match):
    f = tmp_path / "bad.json"
    f.write_text(content)
    out = run_cli("check", str(f))
    assert out.returncode != 0
    assert match in out.stderr and "Traceback" not in out.stderr
    missing = run_cli("check", str(tmp_path / "missing.json"))
    assert missing.returncode != 0 and "cannot read" in missing.stderr and "Traceback" not in missing.stderr


@pytest.mark.parametrize(
    "p, q, r, s, touching, proper",
    [
        ((0, 0), (2, 2), (0, 2), (2, 0), True, True),  # an X: both
        ((0, 0), (2, 0), (1, 0), (1, 1), True, False),  # a T: the end of one on the other
        ((0, 0), (1, 0), (1, 0), (2, 1), True, False),  # a shared end (polygon corners, triangulation chords)
        ((0, 0), (2, 0), (1, 0), (3, 0), True, False),  # collinear overlap
        ((0, 0), (1, 0), (2, 0), (3, 0), False, False),  # collinear apart
        ((0, 0), (1, 1), (2, 0), (3, 1), False, False),  # parallel apart
    ],
)
def test_segments_cross_with_and_without_touching(p, q, r, s, touching, proper):
    """One segment test for the structure checks (touching counts) and the fabrication cell's diagonals (not)."""
    from sb3_span.envs.polygons import segments_cross

    assert segments_cross(p, q, r, s) is touching
    assert segments_cross(p, q, r, s, touching=False) is proper
