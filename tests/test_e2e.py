"""The first whole loop: task (d) of the design's benchmark (a curved contour) taught from a synthetic
recording by a scripted user, saved, converted with the hand-eye result, played on the simulated UR10,
and the executed TCP path compared with the true one. The benchmark (make bench-e2e) runs all four tasks."""

from __future__ import annotations

import pytest

from services.sim_robot.config import SimRobotSettings
from services.sim_robot.ground_truth import X_base_target
from services.sim_robot.urscript import parse
from shared.config import REPO_ROOT
from shared.program_store import ProgramStore
from testbed.e2e import SimulatedCell, run_task
from testbed.tasks import TASKS
from testbed.vision.synthetic import FixturesMissing


@pytest.mark.timeout(600)
def test_contour_taught_by_finger_is_played_on_the_robot_within_the_design_accuracy(tmp_path):
    task = TASKS["d"]()
    try:
        # 8 views (the benchmark's 15 take a minute here; test_handeye holds hand-eye to its target)
        with SimulatedCell(tmp_path, REPO_ROOT / "build" / "recordings" / "tasks", handeye_views=8) as cell, \
                cell.user() as user:
            outcome = run_task(user, task, X_base_target(SimRobotSettings().target), cell.start_vision)
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    program = ProgramStore(tmp_path / "programs.db").load(outcome.program)
    assert [o.kind for o in program.objects] == ["spline"]
    assert 5 <= outcome.spline_waypoints <= 60  # simplified, not one waypoint per frame
    assert outcome.max_mm <= 6.0, outcome.log  # the design reported 6 mm; the benchmark's target is 3
    scripts = list((tmp_path / "programs").glob("*/*.script"))
    assert len(scripts) == 1 and parse(scripts[0].read_text()).statements


def test_deviation_measure_ignores_approach_and_lift_and_catches_a_bump():
    import numpy as np

    from testbed.e2e import deviations
    from testbed.tasks import Task

    line_1 = np.array([[x, -0.10, 0.012] for x in np.linspace(-0.05, 0.05, 50)])
    line_2 = line_1 + [0.0, -0.08, 0.0]  # a parallel edge 80 mm away
    task = Task("t", "two edges", paths=[line_1, line_2])
    taught = [line_1[2:], line_2]  # the first taught from 4 mm into the edge (begin said a little late)
    down = np.linspace([0.0, 0.0, 0.03], [0.0, 0.0, 0.0], 16)  # straight down onto a waypoint, 2 mm steps
    executed = np.vstack([taught[0][0] + down, taught[0], taught[0][-1] + down[::-1],
                          line_2[0] + down, line_2, line_2[-1] + down[::-1]])
    # the 4 mm of the edge never taught count; the last 10 mm of the way down onto it do not
    assert deviations(task, np.eye(4), executed, taught).max() * 1000 == pytest.approx(4.1, abs=0.1)
    taught[0] = line_1
    executed[:16] = line_1[0] + down
    assert deviations(task, np.eye(4), executed, taught).max() < 1e-3
    bumped = executed.copy()
    bumped[16 + 25, 1] += 0.005  # 5 mm off the first edge in the middle
    assert deviations(task, np.eye(4), bumped, taught).max() * 1000 == pytest.approx(5.0, abs=0.6)


def test_deviation_measure_leaves_out_the_lift_between_splines_that_share_a_corner():
    """Task (c): one edge ends where the next begins. The robot lifts there, and comes down again on the
    same corner; that lift counted as 29 mm off the path once the taught corners were within 1 mm of
    each other."""
    import numpy as np

    from testbed.e2e import deviations
    from testbed.tasks import Task

    edge_1 = np.array([[x, -0.10, 0.012] for x in np.linspace(-0.05, 0.05, 50)])
    edge_2 = np.array([[0.05, y, 0.012] for y in np.linspace(-0.10, -0.18, 40)])
    task = Task("t", "two edges", paths=[edge_1, edge_2])
    taught = [edge_1, edge_2 + [0.0, 0.0, -0.0008]]  # the second starts 0.8 mm below where the first ended
    down = np.linspace([0.0, 0.0, 0.03], [0.0, 0.0, 0.0], 16)
    executed = np.vstack([taught[0][0] + down, taught[0], taught[0][-1] + down[::-1],
                          taught[1][0] + down, taught[1], taught[1][-1] + down[::-1]])
    assert deviations(task, np.eye(4), executed, taught).max() < 1.5e-3
