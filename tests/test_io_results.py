"""JSON results laid out for reading (``aerosid.io.results.json_text``): same values."""

import json
import math

import numpy as np
import pytest

from aerosid.io.results import json_text, write_json


def _samples():
    rng = np.random.default_rng(7)
    return {
        "series": rng.standard_normal((50, 3)).tolist(),
        "time": np.linspace(0.0, 1.0, 11).tolist(),
        "cube": rng.standard_normal((2, 3, 2)).tolist(),
        "names": ["a", "b], [c", "{not an object}", 'quote"d'],
        "rows_of_strings": [["x", "y"], ["], [", "z"]],
        "mixed": [1, [2, 3], {"k": [4.5, None, True]}],
        "tuple": (1.0, 2.0),
        "empty": {"list": [], "dict": {}, "rows": [[], []]},
        "scalars": [0.1, -0.0, 1e-300, 12345678901234567890, False, None],
        "deep": [[{"a": 1}], [[1, [2]], 3]],
    }


def test_reads_back_to_the_same_values():
    obj = _samples()
    back = json.loads(json_text(obj))
    expected = json.loads(json.dumps(obj))   # tuples as lists
    assert back == expected
    # float repr round-trips bit for bit
    assert [math.copysign(1, v) for v in back["scalars"][:2]] == [1.0, -1.0]
    assert back["series"] == obj["series"]


def test_layout_a_row_a_line():
    text = json_text({"series": [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], "t": [0.0, 0.5, 1.0]})
    assert text.splitlines() == ['{', ' "series": [', '  [1.0, 2.0],', '  [3.0, 4.0],',
                                 '  [5.0, 6.0]', ' ],', ' "t": [0.0, 0.5, 1.0]', '}']
    # strings inside rows are never split apart
    rows = json_text([["], [", "a"], ["b", "c"]]).splitlines()
    assert rows == ['[', ' ["], [", "a"],', ' ["b", "c"]', ']']


def test_fewer_lines_than_indented_dumps():
    obj = _samples()
    assert len(json_text(obj).splitlines()) < len(json.dumps(obj, indent=1).splitlines()) / 3


@pytest.mark.parametrize("bad", [float("nan"), [1.0, float("inf")], {"a": [[float("-inf")]]}])
def test_refuses_non_finite(bad, tmp_path):
    with pytest.raises(ValueError):
        json_text(bad)
    with pytest.raises(ValueError):
        write_json(tmp_path / "r.json", bad)
    assert list(tmp_path.iterdir()) == []   # nothing half-written is left behind


def test_jsonable_arrays_as_lists_non_finite_as_none():
    from aerosid.estimation.results import jsonable

    assert jsonable({"a": np.array([[1.5, 2.0]]), 3: (np.int32(4), np.float64(np.inf))}) == \
        {"a": [[1.5, 2.0]], "3": [4, None]}
    assert jsonable(np.array([1.0, np.nan, -np.inf])) == [1.0, None, None]
    assert jsonable(np.array([True, False])) == [True, False]
    assert jsonable(np.array(["x"])) == ["x"]
    assert jsonable(np.float64(np.nan)) is None
    # lists as tolist gives them, clean or not, and what only the element walk converts
    assert jsonable([1.0, float("nan"), 2]) == [1.0, None, 2]
    assert jsonable((1, 2.5, True)) == [1, 2.5, True]
    assert jsonable([[1.0, 2.0], [float("inf")]]) == [[1.0, 2.0], [None]]
    assert jsonable([np.float64("nan"), np.float32(1.5), None, "x"]) == [None, 1.5, None, "x"]
    assert jsonable([10**400, -math.inf]) == [10**400, None]
    clean = np.linspace(0.0, 1.0, 7).tolist()
    assert jsonable(clean) == clean and jsonable(clean) is not clean   # a copy, as before
