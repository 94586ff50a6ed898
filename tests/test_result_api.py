"""RunResult where users work: a save / load_run round trip to the bit."""

from __future__ import annotations

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.cli.options import CSV_BYTES_PER_VALUE, CSV_COLUMNS
from hoisttwin.io.runs import load_run


@pytest.fixture(scope="module")
def result():
    return ht.simulate(ht.build_case(case="case2", duration_s=4.0))


@pytest.fixture(scope="module")
def slip_result():
    """A run with more columns (slip: traction_ratio may be inf) on the MuJoCo twin."""
    return ht.simulate(ht.build_case(case="case3", duration_s=3.0, coupling="slip"), "mujoco")


@pytest.mark.parametrize("which", ["result", "slip_result"])
def test_save_and_load_run_round_trip_is_bit_identical(which, request, tmp_path):
    r = request.getfixturevalue(which)
    r.save(tmp_path / "run")
    back = load_run(tmp_path / "run")
    assert list(back.columns) == list(r.columns)
    for name, values in r.columns.items():
        # equal as bits: same value, same sign of zero, inf where inf
        assert np.array_equal(back.columns[name].view(np.uint64), values.view(np.uint64)), \
            name


@pytest.mark.parametrize("which", ["result", "slip_result"])
def test_the_size_estimate_holds_for_full_precision(which, request, tmp_path):
    """cli.options estimates CSV_BYTES_PER_VALUE per value; the file must not be larger."""
    result = request.getfixturevalue(which)
    paths = result.save(tmp_path / "run")
    n_values = len(result.time_s) * len(result.columns)
    per_value = paths["timeseries"].stat().st_size / n_values
    assert per_value <= CSV_BYTES_PER_VALUE, per_value
    assert len(result.columns) <= CSV_COLUMNS  # the estimate's column count covers the run
