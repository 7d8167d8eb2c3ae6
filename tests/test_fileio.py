"""Tests of grop_drake.fileio's JSON helpers."""

import json
import math

import numpy as np
import pytest

from grop_drake.fileio import json_safe, write_json


def test_json_safe_maps_non_finite_numbers_to_none_recursively(tmp_path):
    data = {"a": math.nan, "b": [1.5, math.inf, (-math.inf, np.float64(2.0))],
            "c": {"d": np.float64("nan"), "e": 3, "f": "x", "g": None, "h": True}}
    safe = json_safe(data)
    assert safe == {"a": None, "b": [1.5, None, [None, 2.0]],
                    "c": {"d": None, "e": 3, "f": "x", "g": None, "h": True}}
    # Strict JSON accepts it; the raw data is refused (write_json's allow_nan=False).
    assert json.loads(write_json(tmp_path / "ok.json", safe).read_text()) == safe
    with pytest.raises(ValueError):
        write_json(tmp_path / "bad.json", data)
