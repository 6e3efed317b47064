"""Results in a notebook: plot(), to_pandas(), _repr_html_(), and python -m mascot."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import mascot


@pytest.fixture(scope="module")
def short_run():
    return mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=0.5)


def test_to_pandas_long_and_wide_hold_every_signal_value(short_run):
    r = short_run
    long = r.to_pandas()
    assert len(long) == r.t.size * r.n_agents and list(long.columns[:2]) == ["time", "agent"]
    follower3 = long[long["agent"] == 3]
    np.testing.assert_array_equal(follower3["u"].to_numpy(), r["u"][:, 2])
    np.testing.assert_array_equal(follower3["time"].to_numpy(), r.t)
    wide = r.to_pandas("wide")
    assert wide.shape == (r.t.size, (len(long.columns) - 2) * r.n_agents) and wide.columns.names == ["signal", "agent"]
    np.testing.assert_array_equal(wide[("x", 2)].to_numpy(), r["x"][:, 1])
    assert isinstance(wide.index, pd.Index) and wide.index.name == "time"
    with pytest.raises(ValueError, match="form: unknown option 'tall'; choose one of long, wide"):
        r.to_pandas("tall")


def test_plot_returns_a_figure_with_a_panel_per_signal_and_a_line_per_chosen_follower(short_run):
    fig = short_run.plot(signals=["x", "u"], agents=[2, 4])
    assert isinstance(fig, Figure)
    x_ax, u_ax = fig.axes
    assert [line.get_label() for line in x_ax.get_lines()] == ["follower 2", "follower 4", "leader $x_d$"]
    np.testing.assert_array_equal(u_ax.get_lines()[1].get_ydata(), short_run["u"][:, 3])
    assert len(short_run.plot("dx").axes) == 1
    with pytest.raises(ValueError, match="agents: expected follower numbers from 1 to 4"):
        short_run.plot(agents=[0])
    with pytest.raises(KeyError, match="signal: unknown name 'y'"):
        short_run.plot(signals=["y"])


def test_the_html_summary_names_status_steps_and_peaks(short_run):
    text = short_run._repr_html_()
    assert text.startswith("<table>") and "success" in text
    assert f"{short_run.stats['steps']:,} steps" in text and "peak |u|" in text


def test_python_dash_m_mascot_is_the_mascot_command():
    done = subprocess.run([sys.executable, "-m", "mascot", "--version"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("mascot ")


def test_scenarios_and_sweeps_show_a_compact_table():
    from mascot.scenario import builtin_scenario
    from mascot.studies import builtin_sweep

    scenario = builtin_scenario("case1")._repr_html_()
    assert "Scenario case1" in scenario and "dead_zone: onset 0.0, omega 1.5" in scenario
    assert "scheme1: rho1 50.0" in scenario and "4, 3 graph edges, 1 hearing the leader" in scenario
    sweep = builtin_sweep("directions-case1")._repr_html_()
    assert "256 (chunks of 4)" in sweep and "rtol 1e-08" in sweep and "<td style='text-align:left'>all</td>" in sweep
    assert "DOP853 (I step control)" in sweep
