"""contract/map_file.py: the map file's one writer/reader and the interleaved A/B measurement."""
import pytest

from contract.map_file import MapFileError, ab_pairs, read_map, write_map


def test_ab_pairs_alternates_the_order_and_gives_b_over_a():
    calls = []

    def run(r, tag):
        calls.append((r, tag))
        return {"wall": (2.0 if tag == "B" else 1.0) * (r + 1)}

    res = ab_pairs(3, 2, run, ("wall",))
    assert res == [{"wall": [2.0, 2.0, 2.0]}, {"wall": [2.0, 2.0, 2.0]}]
    assert calls[:4] == [(0, "A"), (0, "B"), (1, "A"), (1, "B")]        # pair 0: A first
    assert calls[4:8] == [(0, "B"), (0, "A"), (1, "B"), (1, "A")]       # pair 1: B first


def test_ab_pairs_after_sees_both_runs():
    seen = []
    ab_pairs(2, 1, lambda r, tag: {"x": 1.0, "tag": tag}, ("x",), lambda p, r, got, row: seen.append(sorted(got)))
    assert seen == [["A", "B"], ["A", "B"]]


def test_write_then_read_and_refuse_a_foreign_file(tmp_path):
    m = {"map": "m", "title": "t", "command": "c", "reference": "r", "error_definition": "e",
         "columns": ["a"], "rows": [[1]], "figure": None, "choice": "", "findings": []}
    assert read_map(write_map(tmp_path, m))["schema"] == 1
    (tmp_path / "x.json").write_text("[]")
    with pytest.raises(MapFileError):
        read_map(tmp_path / "x.json")
