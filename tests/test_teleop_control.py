"""The teleoperation's arithmetic against numbers worked out by hand: the default camera-to-base mapping, the
dead zones, the axis mask, both laws, the ramp's speed limit and the palm filter's jump rejection."""

import numpy as np
import pytest

from services.teleop.config import HandFilter, TeleopSettings
from services.teleop.control import (
    Lock,
    PalmFilter,
    Ramp,
    Teleoperator,
    box_dead_zone,
    radial_dead_zone,
)
from shared import poses
from testbed.teleop import polyline_distance

X_LOCK = poses.pose([0.5, -0.2, 0.4], [np.pi, 0, 0])
P_LOCK = np.array([0.0, 0.1, 0.6])  # palm in the camera frame at lock


def teleoperator(**law) -> Teleoperator:
    cfg = TeleopSettings()
    cfg.position = cfg.position.model_copy(update=law)
    return Teleoperator(cfg)


@pytest.mark.parametrize("hand_teleopcam, robot_base", [
    ((-0.05, 0, 0), (0, 0.05, 0)),   # to the user's right (image left) → base +y, the user's right facing the robot
    ((0, -0.05, 0), (0, 0, 0.05)),   # up (image up) → up
    ((0, 0, -0.05), (-0.05, 0, 0)),  # toward the camera (the robot) → away from the user
])
def test_the_default_mapping_moves_the_robot_the_way_the_user_expects(hand_teleopcam, robot_base):
    target = teleoperator(dead_zone_m=0.0).target(Lock(P_LOCK, X_LOCK), P_LOCK + hand_teleopcam, False, "xyz")
    assert np.allclose(target[:3, 3] - X_LOCK[:3, 3], robot_base, atol=1e-12)
    assert np.allclose(target[:3, :3], X_LOCK[:3, :3])


def test_lock_itself_never_moves_the_robot_and_a_still_hand_stays_inside_the_dead_zone():
    t = teleoperator(dead_zone_m=0.002)
    lock = Lock(P_LOCK, X_LOCK)
    assert np.allclose(t.target(lock, P_LOCK, False, "xyz"), X_LOCK)
    assert np.allclose(t.target(lock, P_LOCK + [0.0015, -0.001, 0.0], False, "xyz"), X_LOCK)


def test_gain_dead_zone_and_axis_mask():
    t = teleoperator(gain=2.0, dead_zone_m=0.002)
    lock = Lock(P_LOCK, X_LOCK)
    moved = t.target(lock, P_LOCK + [-0.05, -0.03, 0.0], False, "y")  # base y 0.05, base z 0.03: only y kept
    offset = np.array([0.0, 0.05, 0.03])
    expected_y = 2.0 * (offset * (1 - 0.002 / np.linalg.norm(offset)))[1]
    assert np.allclose(moved[:3, 3] - X_LOCK[:3, 3], [0.0, expected_y, 0.0])


def test_rotation_turns_about_the_base_axes_through_the_tcp():
    t = teleoperator(rotation_gain_rad_per_m=10.0, dead_zone_m=0.0)
    turned = t.target(Lock(P_LOCK, X_LOCK), P_LOCK + [0.0, -0.05, 0.0], True, "xyz")  # up 5 cm → 0.5 rad about z
    assert np.allclose(turned[:3, 3], X_LOCK[:3, 3])
    delta = poses.rotation(turned) * poses.rotation(X_LOCK).inv()
    assert np.allclose(delta.as_rotvec(), [0.0, 0.0, 0.5])


def test_rate_law_is_zero_inside_the_box_and_grows_beyond_it():
    t = Teleoperator(TeleopSettings())  # box 20 mm, 2 m/s per m
    lock = Lock(P_LOCK, X_LOCK)
    assert not t.twist(lock, P_LOCK + [-0.015, 0, 0], False, "xyz").any()
    twist = t.twist(lock, P_LOCK + [-0.05, 0, 0], False, "xyz")  # 30 mm beyond the box along base +y
    assert np.allclose(twist, [0, 0.06, 0, 0, 0, 0])
    assert np.linalg.norm(t.twist(lock, P_LOCK + [-0.5, 0, 0], False, "xyz")[:3]) == pytest.approx(0.15)
    assert not t.twist(lock, None, False, "xyz").any()


def test_joint_mode_turns_only_the_chosen_joint():
    t = Teleoperator(TeleopSettings())
    speeds = t.joint_speeds(Lock(P_LOCK, X_LOCK), P_LOCK + [-0.06, 0.02, 0.0], 3)  # 40 mm beyond, to the right
    assert np.allclose(speeds, [0, 0, 0.2, 0, 0, 0])


def test_dead_zones():
    assert not radial_dead_zone(np.array([0.001, 0.0, 0.0]), 0.002).any()
    assert np.allclose(radial_dead_zone(np.array([0.01, 0.0, 0.0]), 0.002), [0.008, 0, 0])
    assert np.allclose(box_dead_zone(np.array([0.03, -0.03, 0.01]), 0.02), [0.01, -0.01, 0.0])


def test_the_ramp_interpolates_a_frame_and_keeps_to_the_speed_limit():
    ramp = Ramp(X_LOCK)
    goal = X_LOCK.copy()
    goal[:3, 3] += [0.004, 0.0, 0.0]
    ramp.retarget(goal, now=0.0, duration=1 / 30)
    halfway = ramp.at(1 / 60, 0.008, max_speed=1.0, max_angular=1.0)
    assert halfway[0, 3] - X_LOCK[0, 3] == pytest.approx(0.002)
    far = X_LOCK.copy()
    far[:3, 3] += [0.1, 0.0, 0.0]
    ramp.retarget(far, now=0.0, duration=1 / 30)
    step = ramp.at(1.0, 0.008, max_speed=0.15, max_angular=1.0)
    assert step[0, 3] - halfway[0, 3] == pytest.approx(0.15 * 0.008)


def test_the_lead_on_the_robot_slows_the_target_and_never_makes_it_step_back():
    """The robot reports it is 15 mm behind the target (the limit) and then, from a report older than the
    robot's motion, 30 mm behind: the target holds its distance, never jumps back toward the report (the
    robot would follow that jump, or the bridge refuse it)."""
    ramp = Ramp(X_LOCK)
    far = X_LOCK.copy()
    far[:3, 3] += [0.1, 0.0, 0.0]
    ramp.retarget(far, now=0.0, duration=1 / 30)
    p_tcp = X_LOCK[:3, 3].copy()
    for tick in range(1, 40):  # the robot stays put: the target runs out to 15 mm ahead and waits there
        ramp.at(tick * 0.008, 0.008, 0.15, 1.0, p_tcp, 0.015)
    assert ramp.p_now[0] - p_tcp[0] == pytest.approx(0.015)
    held = ramp.p_now.copy()
    ramp.at(1.0, 0.008, 0.15, 1.0, p_tcp - [0.015, 0.0, 0.0], 0.015)  # a stale report, 30 mm behind the target
    assert np.allclose(ramp.p_now, held), "no step forward, none back"
    ramp.at(1.008, 0.008, 0.15, 1.0, p_tcp + [0.01, 0.0, 0.0], 0.015)  # the robot caught up: on by one step
    assert ramp.p_now[0] - held[0] == pytest.approx(0.15 * 0.008)


def test_a_target_held_back_goes_on_along_the_hands_path_through_its_corners():
    """The hand goes 20 mm along x, then 20 mm along y, twice as fast as the speed cap lets the target
    follow, and the robot reports where the target was 10 ticks before: the target goes through the corner,
    not straight to the newest frame's position (which cut a traced square's corners)."""
    ramp = Ramp(X_LOCK)
    corners = [X_LOCK[:3, 3] + d for d in ([0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.02, 0.02, 0.0])]
    path, t = [], 0.0
    for frame in range(1, 21):  # 2 mm a frame at 30 frames/s: 60 mm/s, against a cap of 30 mm/s
        goal = X_LOCK.copy()
        goal[:3, 3] = (corners[0] + [0.002 * frame, 0.0, 0.0] if frame <= 10
                       else corners[1] + [0.0, 0.002 * (frame - 10), 0.0])
        ramp.retarget(goal, now=t, duration=1 / 30)
        for _ in range(4):
            t += 1 / 120
            p_robot = path[-10][0] if len(path) >= 10 else corners[0]
            path.append((ramp.at(t, 1 / 120, 0.03, 1.0, p_robot, 0.01)[:3, 3].copy(), t))
    for _ in range(400):  # the hand still: the target catches up
        t += 1 / 120
        path.append((ramp.at(t, 1 / 120, 0.03, 1.0, path[-10][0], 0.01)[:3, 3].copy(), t))
    points = np.array([p for p, _ in path])
    assert np.allclose(points[-1], corners[2], atol=1e-9), "it gets there"
    assert polyline_distance(points, np.array(corners)).max() < 1e-9, "on the hand's path all the way"
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert steps.max() <= 0.03 / 120 + 1e-12, "within the speed cap"


def test_a_one_frame_jump_is_not_followed_and_repeated_jumps_mean_lost():
    f = PalmFilter(HandFilter(jump_frames=3))
    p, lost = f.step(0.0, [0.0, 0.0, 0.6])
    assert p is not None and not lost
    assert f.step(1 / 30, [0.2, 0.0, 0.6]) == (None, False)  # a mis-detection 20 cm off
    p, lost = f.step(2 / 30, [0.001, 0.0, 0.6])
    assert p is not None and not lost and abs(p[0]) < 0.001
    for i in range(2):
        assert f.step((3 + i) / 30, [0.3, 0.0, 0.6]) == (None, False)
    assert f.step(5 / 30, [0.3, 0.0, 0.6]) == (None, True)


def test_the_filter_takes_the_jitter_out_of_a_still_hand():
    rng = np.random.default_rng(1)
    f = PalmFilter(HandFilter())
    out = [f.step(i / 30, np.array([0.0, 0.1, 0.6]) + rng.normal(0, 0.001, 3))[0] for i in range(300)]
    assert np.std(np.array(out[30:]), axis=0).max() < 0.0005  # raw σ 1 mm: under half of it


def test_the_ramp_turns_no_faster_than_its_limit_and_reports_the_pose_it_commands():
    ramp = Ramp(X_LOCK)
    goal = X_LOCK.copy()
    goal[:3, :3] = poses.rotation(poses.pose([0, 0, 0], [0, 0, 0.5])).as_matrix() @ X_LOCK[:3, :3]
    ramp.retarget(goal, now=0.0, duration=1 / 30)
    X = ramp.at(1.0, 0.008, max_speed=1.0, max_angular=0.6)
    assert poses.difference(X_LOCK, X)[1] == pytest.approx(0.6 * 0.008, rel=1e-6)
    assert np.allclose(ramp.pose6(), poses.to_pose(X), atol=1e-12)
    for i in range(200):
        X = ramp.at(1.0 + i * 0.008, 0.008, max_speed=1.0, max_angular=0.6)
    assert np.allclose(X, goal, atol=1e-9), "and gets there"
