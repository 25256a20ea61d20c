"""The screen's columns (`screen.ScreenColumns`): a sweep's table cells are the flattened
`to_dict` of the same row, whatever mix of dict / None, lists and booleans a column holds."""

from __future__ import annotations

import math

from mehpp_cad.screen import ScreenColumns
from mehpp_cad.sweep.batch import flatten
from mehpp_cad.sweep.store import _cell


def _expected(cols: ScreenColumns, i: int) -> tuple[tuple[str, ...], tuple]:
    """The path before the columns: flatten(to_dict), each cell through the store's _cell."""
    flat = flatten(cols.nested(i))
    return tuple(flat), tuple(_cell(v) for v in flat.values())


def test_store_rows_equal_the_flattened_dicts():
    bar = {"max": 0.05, "median": 0.02, "designs": 23, "this_design": None}
    cols = ScreenColumns(
        names=("design", "passes", "a", "sequence.order", "section.error_bar", "section.notes", "ratio",
               "warnings", "range_mm"),
        values=(["d0", "d1", "d2", "d3"], [True, False, True, True], [1.0, -0.0, 0.0, math.inf],
                [["left", "right"], ["right", "left"], ["left", "right"], ["left", "right"]],
                [dict(bar), None, {**bar, "this_design": 0.01}, None],
                [[], ["a note"], [], ["a note", "an other"]], [0.5, None, 2.0, None],
                [["w1"], [], ["w1"], ["w2 \"quoted\", comma"]], [[0.0, 5.5], [-0.0, 1.0], [0.1, 0.2], [1e-300, 2.0]]))
    rows = cols.store_rows()
    for i in range(len(cols)):
        assert rows[i] == _expected(cols, i)
        assert [type(v) for v in rows[i][1]] == [type(v) for v in _expected(cols, i)[1]]
        assert cols.flat(i) == dict(zip(*_expected(cols, i)))
    assert cols.store_rows([2, 1]) == [rows[2], rows[1]]
    # lists encoded once per distinct value: equal floats and ints are two texts, so are 0.0 and -0.0
    lists = ScreenColumns(names=("r",), values=([[1.0, 2.0], [1, 2], [1.0, 2.0], [math.nan, 1.0], [math.nan, 1.0],
                                                 [0.0, 1.0], [-0.0, 1.0], ["a"], ["a"], [True, 2.0], [1.0, 2.0]],))
    assert [r[1][0] for r in lists.store_rows()] == ["[1.0, 2.0]", "[1, 2]", "[1.0, 2.0]", "[NaN, 1.0]", "[NaN, 1.0]",
                                                    "[0.0, 1.0]", "[-0.0, 1.0]", '["a"]', '["a"]', "[true, 2.0]",
                                                    "[1.0, 2.0]"]
    assert all(r == _expected(lists, i) for i, r in enumerate(lists.store_rows()))
    # a column of dicts with the same keys in every row is spread into one names tuple for all rows
    same = ScreenColumns(names=("x", "bar"), values=([1.0, 2.0], [dict(bar), dict(bar)]))
    assert {r[0] for r in same.store_rows()} == {("x", "bar.max", "bar.median", "bar.designs", "bar.this_design")}
    assert [r == _expected(same, i) for i, r in enumerate(same.store_rows())] == [True, True]


def test_nested_rows_are_fresh():
    cols = ScreenColumns(names=("a.b", "a.c", "d"), values=([[1.0]], [{"k": 1}], ["x"]))
    x = cols.nested(0)
    assert x == {"a": {"b": [1.0], "c": {"k": 1}}, "d": "x"}
    x["a"]["b"].append(2.0)
    x["a"]["c"]["k"] = 5
    assert cols.nested(0) == {"a": {"b": [1.0], "c": {"k": 1}}, "d": "x"}
