"""The gutter task's figures read as data: the learning curve marks its best moving mean, the
behaviour figure the largest angle the human holds under each metric set."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.report.gutter import MAXIMUM, behaviour_plot, learning_curve_plot, moving_average
from hrcopt.tasks.gutter import LearningCurve


def test_the_learning_curve_marks_its_best_moving_mean():
    returns = np.array([-50.0, -40, -30, -35, -10, -12, -5, -20, -8, -9] * 10)
    ax = learning_curve_plot(LearningCurve("episode", returns, np.full(returns.size, 5))).axes[0]
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    mean = moving_average(returns, max(1, returns.size // 50))
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((int(np.argmax(mean)) + 1, mean.max()))


def test_the_behaviour_figure_marks_the_largest_angle_of_each_metric_set():
    runs = {"time": {"time": np.array([0.0, 0.1, 0.2, 0.3]), "ball_position": np.array([-0.4, -0.2, 0.0, 0.0]),
                     "robot_angle": np.array([10.0, -30.0, 0.0]), "human_posture": np.array([12.0, -25.0, 3.0])},
            "time+posture": {"time": np.array([0.0, 0.1, 0.2, 0.3]), "ball_position": np.array([-0.4, -0.3, -0.1, 0.0]),
                             "robot_angle": np.array([10.0, 5.0, 0.0]), "human_posture": np.array([15.0, 18.0, 2.0])}}
    from types import SimpleNamespace

    bottom = behaviour_plot({name: SimpleNamespace(**run) for name, run in runs.items()}).axes[2]
    marks = sorted((line.get_ydata()[0], line.get_xdata()[0]) for line in bottom.lines if line.get_gid() == MAXIMUM)
    assert [v for m in marks for v in m] == pytest.approx([-25.0, 0.15, 18.0, 0.15])
