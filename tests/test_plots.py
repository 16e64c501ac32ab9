"""The figures draw the record: each plotted curve is compared with the record's arrays it
claims to show (a figure of the wrong quantity, joint or unit fails), and plot_run writes
one PNG per figure."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from puma_redundancy.app.plots import (CLEARANCE_FIGURE, FIGURE_NAMES, REVOLUTIONS_FIGURE, _pyplot, figures,
                                       plot_run)
from puma_redundancy.app.scenarios import run_scenario
from puma_redundancy.robot.plant import LINK_GEOMS

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def obstacle_run():
    return run_scenario("obstacle_pinv", ["sim.duration=0.3"])


@pytest.fixture(scope="module")
def obstacle_figures(obstacle_run):
    plt = _pyplot()
    figs = figures(obstacle_run.record, obstacle_run.params, plt=plt)
    yield figs
    for fig in figs.values():
        plt.close(fig)


def _line(ax, label=None, index=0):
    lines = [ln for ln in ax.get_lines() if label is None or ln.get_label() == label]
    return lines[index].get_xydata()


def test_joint_figure_draws_each_joint_and_its_limits(obstacle_run, obstacle_figures):
    rec = obstacle_run.record
    axes = np.array(obstacle_figures["joints.png"].axes).reshape(3, 2)
    for i in range(3):
        xy = _line(axes[i, 0])
        np.testing.assert_array_equal(xy[:, 0], rec.t)
        np.testing.assert_allclose(xy[:, 1], np.rad2deg(rec.q[:, i]), rtol=1e-12)
        np.testing.assert_allclose(_line(axes[i, 1])[:, 1], rec.dq[:, i], rtol=1e-12)
        limits = sorted(ln.get_ydata()[0] for ln in axes[i, 0].get_lines()[1:])
        np.testing.assert_allclose(limits, np.rad2deg([rec.q_min[i], rec.q_max[i]]))


def test_torque_figure_draws_commanded_and_applied(obstacle_run, obstacle_figures):
    rec = obstacle_run.record
    for i, ax in enumerate(obstacle_figures["torques.png"].axes):
        np.testing.assert_array_equal(_line(ax, "commanded")[:, 1], rec.tau_cmd[:, i])
        np.testing.assert_array_equal(_line(ax, "applied")[:, 1], rec.tau_applied[:, i])


def test_error_figure_draws_plant_minus_desired_in_mm(obstacle_run, obstacle_figures):
    rec = obstacle_run.record
    for i, ax in enumerate(obstacle_figures["errors.png"].axes):
        np.testing.assert_allclose(_line(ax)[:, 1], (rec.x[:, i] - rec.xd[:, i]) * 1e3, rtol=1e-12)


def test_path_figure_draws_desired_and_plant_paths(obstacle_run, obstacle_figures):
    rec = obstacle_run.record
    ax = obstacle_figures["path.png"].axes[0]
    np.testing.assert_array_equal(_line(ax, "desired"), rec.xd)
    np.testing.assert_array_equal(_line(ax, "actual (plant)"), rec.x)


def test_clearance_figure_draws_each_link_in_mm(obstacle_run, obstacle_figures):
    rec = obstacle_run.record
    ax = obstacle_figures[CLEARANCE_FIGURE].axes[0]
    for i, name in enumerate(LINK_GEOMS):
        np.testing.assert_allclose(_line(ax, name)[:, 1], rec.clearance[:, i] * 1e3, rtol=1e-12)


def test_revolution_figure_overlays_each_revolution():
    r = run_scenario("drift_pinv", ["trajectory.revolutions=2", "trajectory.period=0.2",
                                    "trajectory.accel_time=0.05"])
    plt = _pyplot()
    figs = figures(r.record, r.params, plt=plt)
    try:
        assert list(figs) == [*FIGURE_NAMES, REVOLUTIONS_FIGURE]
        axes = np.array(figs[REVOLUTIONS_FIGURE].axes).reshape(3, 2)
        per = int(round(0.2 / r.record.dt))
        for i in range(3):
            first, second = _line(axes[i, 0], index=0), _line(axes[i, 0], index=1)
            np.testing.assert_allclose(first[:, 1], np.rad2deg(r.record.q[:per, i]), rtol=1e-12)
            np.testing.assert_allclose(second[:, 1], np.rad2deg(r.record.q[per:2 * per, i]), rtol=1e-12)
            diff = np.abs(r.record.q[per:2 * per, i] - r.record.q[:per, i])
            np.testing.assert_allclose(_line(axes[i, 1])[:, 1], np.maximum(diff, 1e-14), rtol=1e-12)
    finally:
        for fig in figs.values():
            plt.close(fig)


def test_plot_run_writes_each_figure_as_png(obstacle_run, tmp_path):
    paths = plot_run(obstacle_run.record, obstacle_run.params, tmp_path)
    assert [p.name for p in paths] == [*FIGURE_NAMES, CLEARANCE_FIGURE]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
