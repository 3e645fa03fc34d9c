"""The simulated arm: joint state, kinematics with the tool, and the motions it executes (paths, servo and
speed streams). A motion that cannot be carried out raises Fault; the controller turns it into a protective
stop. Units: m, rad, s."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from services.sim_robot import ur10
from services.sim_robot.config import SimRobotSettings
from services.sim_robot.motion import JointPath, SpeedProfile, ToolPath, ToolWaypoint
from shared.poses import matrix_rotvec, rotvec_matrix

STOP_DECELERATION = 4.0  # m/s², rad/s²: a stop the program did not ask for


class Fault(Exception):
    """A reason for a protective stop."""


class PathMotion:
    def __init__(self, path: JointPath | ToolPath, v: float, a: float, on_segment: Callable[[int], None] | None = None):
        self.path, self.profile = path, SpeedProfile(path.length, v, a)
        self.on_segment, self.segment = on_segment, -1

    @property
    def done(self) -> bool:
        return self.profile.done

    def stop(self, deceleration: float) -> None:
        self.profile.stop(deceleration)

    def step(self, arm: Arm, dt: float) -> np.ndarray:
        s = self.profile.step(dt)
        if isinstance(self.path, JointPath):
            return self.path.q_at(s)
        if self.on_segment is not None and (k := self.path.segment_at(s)) != self.segment:
            self.segment = k
            self.on_segment(k)
        return arm.solve(self.path.pose_at(s))


class ServoMotion:
    """servoj: follow a stream of joint targets, reaching each within its `t`."""

    def __init__(self, q_target: np.ndarray, t: float):
        self.q_target, self.t, self.done = q_target, t, False

    def stop(self, deceleration: float) -> None:
        self.done = True

    def step(self, arm: Arm, dt: float) -> np.ndarray:
        fraction = min(1.0, dt / max(self.t, dt))
        step = np.clip((self.q_target - arm.q) * fraction, -ur10.MAX_JOINT_SPEED * dt, ur10.MAX_JOINT_SPEED * dt)
        return arm.q + step


class ToolServoMotion:
    """servol: the same stream of targets, followed linearly in tool space (as URScript's servol is): the
    TCP moves a fraction of the way to the target pose each cycle. A target that only turns the tool leaves
    the TCP where it is however late or bunched the stream arrives; following it in joint space did not."""

    def __init__(self, X_target: np.ndarray, t: float):
        self.X_target, self.t, self.done = X_target, t, False

    def stop(self, deceleration: float) -> None:
        self.done = True

    def step(self, arm: Arm, dt: float) -> np.ndarray:
        fraction = min(1.0, dt / max(self.t, dt))
        X_now = arm.tcp()
        turn = matrix_rotvec(self.X_target[:3, :3] @ X_now[:3, :3].T)
        for _ in range(4):  # a step beyond the joint speed limit is shortened along the line, not in joints
            X = X_now.copy()
            X[:3, 3] += (self.X_target[:3, 3] - X_now[:3, 3]) * fraction
            X[:3, :3] = rotvec_matrix(turn * fraction) @ X_now[:3, :3]
            q = arm.solve(X)
            over = float(np.max(np.abs(q - arm.q) / (ur10.MAX_JOINT_SPEED * dt)))
            if over <= 1.0:
                return q
            fraction *= 0.98 / over
        return q


class SpeedMotion:
    """speedl: a tool velocity in the base frame, reached and left at acceleration `a`."""

    def __init__(self, xd: np.ndarray, a: float):
        self.target, self.a, self.v, self.done = np.asarray(xd, float), float(a), np.zeros(6), False
        self.stopping = False

    def set(self, xd: np.ndarray, a: float) -> None:
        self.target, self.a, self.stopping = np.asarray(xd, float), float(a), False

    def stop(self, deceleration: float) -> None:
        self.target, self.a, self.stopping = np.zeros(6), float(deceleration), True

    def step(self, arm: Arm, dt: float) -> np.ndarray:
        dv = self.target - self.v
        for part in (slice(0, 3), slice(3, 6)):
            n = np.linalg.norm(dv[part])
            limit = self.a * dt * (1.0 if part.start == 0 else 10.0)  # rotation: rad/s² about 10x m/s²
            if n > limit:
                dv[part] *= limit / n
        self.v = self.v + dv
        if self.stopping and not self.v.any():
            self.done = True
        X = arm.tcp()
        X[:3, 3] += self.v[:3] * dt
        X[:3, :3] = rotvec_matrix(self.v[3:] * dt) @ X[:3, :3]
        return arm.solve(X)


class JointSpeedMotion:
    """speedj: joint speeds, reached and left at acceleration `a` (rad/s²)."""

    def __init__(self, qd: np.ndarray, a: float):
        self.target, self.a, self.v = np.asarray(qd, float), float(a), np.zeros(6)
        self.done = self.stopping = False

    def set(self, qd: np.ndarray, a: float) -> None:
        self.target, self.a, self.stopping = np.asarray(qd, float), float(a), False

    def stop(self, deceleration: float) -> None:
        self.target, self.a, self.stopping = np.zeros(6), float(deceleration), True

    def step(self, arm: Arm, dt: float) -> np.ndarray:
        self.v = self.v + np.clip(self.target - self.v, -self.a * dt, self.a * dt)
        if self.stopping and not self.v.any():
            self.done = True
        q = arm.q + self.v * dt
        arm.check_workspace(arm.tcp(q)[:3, 3])
        return q


class Arm:
    def __init__(self, cfg: SimRobotSettings):
        self.q = np.array(cfg.home_q, float)
        self.qd = np.zeros(6)
        self.tcp_speed = np.zeros(6)
        self.X_flange_tcp = np.eye(4)
        self.motion = None
        self.servo_targets = 0  # servo targets taken (for the benchmark)
        self._workspace = (np.array(cfg.workspace_min), np.array(cfg.workspace_max))

    # ---- geometry -------------------------------------------------------------------------------------

    def tcp(self, q=None) -> np.ndarray:
        return ur10.fk(self.q if q is None else q) @ self.X_flange_tcp

    def solve(self, X_base_tcp: np.ndarray, q_near=None) -> np.ndarray:
        """Joint angles for a TCP pose near the current ones, or a Fault."""
        self.check_workspace(X_base_tcp[:3, 3])
        q = ur10.ik_nearest(X_base_tcp @ np.linalg.inv(self.X_flange_tcp), self.q if q_near is None else q_near)
        if q is None:
            raise Fault("inverse kinematics failed: the pose is out of reach")
        return q

    def check_workspace(self, p_base: np.ndarray) -> None:
        lo, hi = self._workspace
        if np.any(p_base < lo - 1e-9) or np.any(p_base > hi + 1e-9):
            raise Fault(f"position {np.round(p_base, 4).tolist()} is outside the safety workspace")

    def _validate_tool_path(self, waypoints: list[ToolWaypoint]) -> None:
        """Before a move starts, as a controller does: every waypoint must be reachable. A singularity on the
        way shows while moving (the joint speed limit): checking every 5 mm of a long path up front took
        seconds of the control loop here, and the RTDE stream stalled with it."""
        q = self.q
        for w in waypoints:
            q = self.solve(w.X_base_tcp, q)

    def reachable(self, X_base_tcp) -> bool:
        try:
            self.solve(X_base_tcp)
            return True
        except Fault:
            return False

    # ---- motions ----------------------------------------------------------------------------------------

    def move_joint(self, q_target, v: float, a: float) -> None:
        q_target = np.asarray(q_target, float)
        if np.any(np.abs(q_target) > ur10.JOINT_LIMIT_RAD):
            raise Fault("joint target beyond the ±360° joint limits")
        path = JointPath(self.q.copy(), q_target)
        for s in np.linspace(0, path.length, 20):
            self.check_workspace(self.tcp(path.q_at(s))[:3, 3])
        self.motion = PathMotion(path, v, a)

    def move_tool(self, waypoints: list[ToolWaypoint], v: float, a: float, on_segment=None) -> None:
        self._validate_tool_path(waypoints)
        path = ToolPath.through(self.tcp(), waypoints)
        self.motion = PathMotion(path, v, a, on_segment)

    def servo(self, q_target, t: float) -> None:
        self.servo_targets += 1
        if isinstance(self.motion, ServoMotion):
            self.motion.q_target, self.motion.t = np.asarray(q_target, float), t
        else:
            self.motion = ServoMotion(np.asarray(q_target, float), t)

    def servo_tool(self, X_base_tcp: np.ndarray, t: float) -> None:
        self.servo_targets += 1
        self.check_workspace(X_base_tcp[:3, 3])  # a Fault now, not halfway there (out of reach: on the way)
        if isinstance(self.motion, ToolServoMotion):
            self.motion.X_target, self.motion.t = X_base_tcp, t
        else:
            self.motion = ToolServoMotion(X_base_tcp, t)

    def speed(self, xd, a: float) -> None:
        if isinstance(self.motion, SpeedMotion):
            self.motion.set(xd, a)
        else:
            self.motion = SpeedMotion(xd, a)

    def speed_joints(self, qd, a: float) -> None:
        if isinstance(self.motion, JointSpeedMotion):
            self.motion.set(qd, a)
        else:
            self.motion = JointSpeedMotion(qd, a)

    def stop_motion(self, deceleration: float = STOP_DECELERATION) -> None:
        if self.motion is not None:
            self.motion.stop(deceleration)

    def halt(self) -> None:
        """Stand still at once (a protective stop)."""
        self.motion, self.qd, self.tcp_speed = None, np.zeros(6), np.zeros(6)

    @property
    def steady(self) -> bool:
        return self.motion is None and not self.qd.any()

    def step(self, dt: float, motion_dt: float, moving: bool) -> None:
        """Advance the motion by `motion_dt` (the speed slider scales it) over a cycle of `dt`; Fault if the
        motion breaks a limit (the arm then stays where it was)."""
        if self.motion is None or not moving:  # still, as most cycles are: no kinematics to compute
            if self.motion is not None and self.motion.done:
                self.motion = None
            self.qd, self.tcp_speed = np.zeros(6), np.zeros(6)
            return
        q_before, X_before = self.q.copy(), self.tcp()
        try:
            q = self.motion.step(self, motion_dt)
            if np.any(np.abs(q) > ur10.JOINT_LIMIT_RAD):
                raise Fault("joint limit reached")
            if np.any(np.abs(q - self.q) > ur10.MAX_JOINT_SPEED * dt * 1.5 + 1e-9):
                raise Fault("joint speed limit exceeded (singularity)")
            self.q = q
        finally:
            if self.motion is not None and self.motion.done:
                self.motion = None
            self.qd = (self.q - q_before) / dt
            X = self.tcp()
            self.tcp_speed = np.concatenate([(X[:3, 3] - X_before[:3, 3]) / dt,
                                             matrix_rotvec(X[:3, :3] @ X_before[:3, :3].T) / dt])
