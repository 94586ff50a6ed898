"""RunResult where users work: to_pandas(), plot(), and a save / load_run round trip to the bit."""

from __future__ import annotations

import builtins
import csv
import subprocess
import sys

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.cli.options import CSV_BYTES_PER_VALUE, CSV_COLUMNS
from hoisttwin.io.runs import load_run
from hoisttwin.plant.result import ALL_COLUMNS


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


def test_to_pandas_has_the_csv_columns_and_time_index(result, tmp_path):
    frame = result.to_pandas()
    paths = result.save(tmp_path / "run")
    with open(paths["timeseries"], encoding="utf-8") as fh:
        header = next(csv.reader(fh))
    assert frame.index.name == "time_s"
    assert list(frame.columns) == header[1:]
    assert np.array_equal(frame.index.to_numpy(), result.time_s)
    for name in frame.columns:
        assert np.array_equal(frame[name].to_numpy(), result[name]), name
    assert frame.attrs["units"]["car_position_m"] == ALL_COLUMNS["car_position_m"][0]


def test_to_pandas_without_pandas_says_how_to_get_it(result, monkeypatch):
    real = builtins.__import__

    def no_pandas(name, *args, **kw):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("No module named 'pandas'")
        return real(name, *args, **kw)

    monkeypatch.setitem(sys.modules, "pandas", None)
    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"hoisttwin\[pandas\]"):
        result.to_pandas()


def test_plot_returns_a_figure_of_the_default_panels(result):
    from matplotlib.figure import Figure

    from hoisttwin.viz.run_plot import DEFAULT_PANELS

    fig = result.plot()
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == len(DEFAULT_PANELS)
    labels = [line.get_label() for line in axes[0].get_lines()]
    assert labels == ["car_position_m", "car_position_ref_m"]  # with its reference
    assert ht.plot_run(result, columns=["car_speed_m_s", ("rope_tension_car_N",)]) \
        .get_axes()[1].get_ylabel() == "N"


def test_plot_into_given_axes_and_bad_column(result):
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(2, 1)
    assert result.plot(columns=["motor_torque_Nm", "stator_angle_rad"], axes=axes) is fig
    with pytest.raises(KeyError, match="no column 'nope'"):
        result.plot(columns=["nope"])
    with pytest.raises(ValueError, match="one per panel"):
        result.plot(columns=["motor_torque_Nm"], axes=axes)


def test_plot_is_registered_by_the_viz_layer_and_imports_matplotlib_lazily():
    """The plant layer does not import viz; the facade wires the plot function in, and
    neither costs a matplotlib import until a figure is drawn."""
    code = ("import sys, hoisttwin as ht; ht.simulate; "
            "from hoisttwin.plant import result as r; "
            "print(r._PLOTTER['run'].__module__, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["hoisttwin.viz.run_plot", "False"]
