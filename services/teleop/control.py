"""The teleoperation's arithmetic, free of the bus: the hand filter, the camera-to-base mapping with its dead
zone and axis mask, both control laws, and the ramp that interpolates the 30 FPS hand between the
controller's cycles. Poses are shared/poses.py's 4x4 matrices; m, rad, s."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OneEuroFilter import OneEuroFilter
from scipy.spatial.transform import Rotation

from services.teleop.config import HandFilter, TeleopSettings
from shared import poses

AXES = "xyz"


def axis_mask(axes: str) -> np.ndarray:
    return np.array([1.0 if a in axes else 0.0 for a in AXES])


def radial_dead_zone(v: np.ndarray, radius: float) -> np.ndarray:
    """Zero inside the sphere; outside it, shortened by the radius (no step at its edge)."""
    n = float(np.linalg.norm(v))
    return np.zeros(3) if n <= radius else v * (1.0 - radius / n)


def box_dead_zone(v: np.ndarray, half: float) -> np.ndarray:
    """Per axis: zero inside the box, the distance beyond its face outside."""
    return np.sign(v) * np.maximum(np.abs(v) - half, 0.0)


def clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


class PalmFilter:
    """One Euro per axis on camera timestamps; a frame that jumps `jump_m` from the last kept one is refused
    (the filter keeps its state), and `jump_frames` refusals in a row mean the hand is lost."""

    def __init__(self, cfg: HandFilter):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        c = self.cfg
        self.axes = [OneEuroFilter(30.0, c.min_cutoff_hz, c.beta, c.d_cutoff_hz) for _ in range(3)]
        self.last: np.ndarray | None = None
        self.jumps = 0

    def step(self, stamp_s: float, p_camera) -> tuple[np.ndarray | None, bool]:
        """(filtered palm or None for a refused frame, lost after too many jumps)."""
        p = np.asarray(p_camera, float)
        if self.last is not None and np.linalg.norm(p - self.last) > self.cfg.jump_m:
            self.jumps += 1
            return None, self.jumps >= self.cfg.jump_frames
        self.jumps = 0
        self.last = p
        return np.array([f(float(x), stamp_s) for f, x in zip(self.axes, p)]), False


@dataclass
class Lock:
    """What "lock" registered: the palm (camera frame) and the TCP the hand's offset is added to."""

    p_hand_teleopcam: np.ndarray
    X_base_tcp: np.ndarray


class Teleoperator:
    """Hand offset → robot command for the active motion, axes and law."""

    def __init__(self, cfg: TeleopSettings):
        self.cfg = cfg
        self.R_base_teleopcam = np.array(cfg.mapping.R_base_teleopcam, float)

    def offsets(self, lock: Lock, p_hand_teleopcam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(offset in the camera frame, the same mapped to the base frame)."""
        offset_teleopcam = p_hand_teleopcam - lock.p_hand_teleopcam
        return offset_teleopcam, self.R_base_teleopcam @ offset_teleopcam

    def target(self, lock: Lock, p_hand_teleopcam: np.ndarray, rotation: bool, axes: str) -> np.ndarray:
        """Position law: X_base_tcp to servo to."""
        law = self.cfg.position
        _, offset_base = self.offsets(lock, p_hand_teleopcam)
        offset_base = radial_dead_zone(offset_base, law.dead_zone_m) * axis_mask(axes)
        X = lock.X_base_tcp.copy()
        if rotation:  # turn about the base axes through the TCP
            turn = Rotation.from_rotvec(law.rotation_gain_rad_per_m * offset_base)
            X[:3, :3] = turn.as_matrix() @ X[:3, :3]
        else:
            X[:3, 3] = X[:3, 3] + law.gain * offset_base
        return X

    def twist(self, lock: Lock, p_hand_teleopcam: np.ndarray | None, rotation: bool, axes: str) -> np.ndarray:
        """Rate law: the TCP twist (base frame); zero for no hand."""
        if p_hand_teleopcam is None:
            return np.zeros(6)
        law, limits = self.cfg.rate, self.cfg.limits
        _, offset_base = self.offsets(lock, p_hand_teleopcam)
        beyond = box_dead_zone(offset_base, law.box_half_m) * axis_mask(axes)
        if rotation:
            return np.concatenate([np.zeros(3), clip_norm(law.angular_per_m * beyond, limits.max_angular_speed_rads)])
        return np.concatenate([clip_norm(law.speed_per_m * beyond, limits.max_speed_mps), np.zeros(3)])

    def joint_speeds(self, lock: Lock, p_hand_teleopcam: np.ndarray | None, joint: int) -> np.ndarray:
        """Joint mode: joint `joint` (1-6) turns by the hand's offset along the drive direction, beyond the box."""
        speeds = np.zeros(6)
        if p_hand_teleopcam is None:
            return speeds
        cfg = self.cfg.joint
        offset_teleopcam, _ = self.offsets(lock, p_hand_teleopcam)
        drive = float(np.dot(offset_teleopcam, np.asarray(cfg.drive_teleopcam) / np.linalg.norm(cfg.drive_teleopcam)))
        beyond = float(box_dead_zone(np.array([drive]), self.cfg.rate.box_half_m)[0])
        speeds[joint - 1] = float(np.clip(cfg.rad_per_s_per_m * beyond, -cfg.max_speed_rads, cfg.max_speed_rads))
        return speeds


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions in scipy's (x, y, z, w) order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def _conj(q: np.ndarray) -> np.ndarray:
    return np.array([-q[0], -q[1], -q[2], q[3]])


def _rotvec(q: np.ndarray) -> np.ndarray:
    q = q if q[3] >= 0 else -q
    n = float(np.linalg.norm(q[:3]))
    return 2.0 * q[:3] if n < 1e-12 else q[:3] / n * (2.0 * np.arctan2(n, q[3]))


class Ramp:
    """From one pose to the next over one camera frame period: the 125 Hz servo stream between 30 FPS hands.
    Each step is capped (m and rad per second), so the robot stays inside its limits. A target held back (the
    speed cap, a robot that falls behind) goes on along the hand's path, through the frames' positions it has
    not reached, not straight to the newest (which cut the square's corners by up to 12 mm on a busy
    machine). Quaternions inside: the stream asks for a pose every 8 ms, and scipy's per-call cost was a
    third of a core here."""

    MAX_VIA = 300  # frames' positions kept to go through (10 s of a held-back target); the oldest are dropped

    def __init__(self, X_start: np.ndarray):
        self.p_now, self.q_now = X_start[:3, 3].copy(), Rotation.from_matrix(X_start[:3, :3]).as_quat()
        self.via: list[np.ndarray] = []  # the frames' positions before p_from not yet reached, oldest first
        self.hold()
        self.t0, self.duration = 0.0, 1.0

    @property
    def X_now(self) -> np.ndarray:
        return poses.matrix(poses.quat_matrix(self.q_now), self.p_now)

    def pose6(self) -> tuple[float, ...]:
        """The pose commanded now as UR writes it (x, y, z, rotation vector)."""
        return (*map(float, self.p_now), *map(float, _rotvec(self.q_now)))

    def retarget(self, X_to: np.ndarray, now: float, duration: float) -> None:
        if float(np.linalg.norm(self.p_to - self.p_now)) > 1e-9:  # the last frame's position not reached
            self.via = [*self.via, self.p_to][-self.MAX_VIA:]
        self.p_from, self.q_from = self.p_to.copy(), self.q_now.copy()
        q_to = Rotation.from_matrix(X_to[:3, :3]).as_quat()
        self.p_to, self.q_to = X_to[:3, 3].copy(), q_to if np.dot(q_to, self.q_from) >= 0 else -q_to
        self.t0, self.duration = now, max(duration, 1e-3)

    def hold(self) -> None:
        self.p_from = self.p_to = self.p_now.copy()
        self.q_from = self.q_to = self.q_now.copy()
        self.via = []

    def at(self, now: float, dt: float, max_speed: float, max_angular: float,
           p_robot: np.ndarray | None = None, max_lead: float = np.inf) -> np.ndarray:
        """The pose commanded now, on from the last by at most max_speed * dt along the path. p_robot: where
        the robot says it is; the target then goes no farther than max_lead (m) from it, or than it was if that
        was farther (a report from before the robot went on, a robot that fell behind): it slows down or
        stops, never steps back or jumps, which the robot would follow."""
        s = float(np.clip((now - self.t0) / self.duration, 0.0, 1.0))
        p_goal = (1 - s) * self.p_from + s * self.p_to
        radius = np.inf if p_robot is None else max(max_lead, float(np.linalg.norm(self.p_now - p_robot)))
        budget = max_speed * dt
        while True:  # through the via points, then toward the goal, as far as the budget and the lead let it
            q = self.via[0] if self.via else p_goal
            step = _step_within(self.p_now, q, budget, p_robot, radius)
            if step is not None:
                self.p_now = step
                break
            budget -= float(np.linalg.norm(q - self.p_now))  # there, with budget to spare
            self.p_now = q.copy()
            if not self.via:
                break
            self.via.pop(0)
        q_goal = (1 - s) * self.q_from + s * self.q_to  # neighbouring frames: nlerp is slerp
        q_goal = q_goal / np.linalg.norm(q_goal)
        turn = _rotvec(_qmul(q_goal, _conj(self.q_now)))
        angle, limit = float(np.linalg.norm(turn)), max_angular * dt
        if angle > limit:
            half = 0.5 * limit
            axis = turn / angle
            q_goal = _qmul(np.array([*(axis * np.sin(half)), np.cos(half)]), self.q_now)
        self.q_now = q_goal / np.linalg.norm(q_goal)
        return self.X_now


def _step_within(p: np.ndarray, q: np.ndarray, budget: float, centre: np.ndarray | None,
                 radius: float) -> np.ndarray | None:
    """From p toward q by at most `budget` (m), and no farther than `radius` from `centre` (p itself is
    within it): the point reached, or None when q is reached within both."""
    v = q - p
    length = float(np.linalg.norm(v))
    if length < 1e-12:
        return None
    u = v / length
    reach = budget
    if centre is not None and np.isfinite(radius):  # where the segment leaves the ball: |p - c + f u| = r
        w = p - centre
        b = float(np.dot(u, w))
        reach = min(reach, -b + float(np.sqrt(max(b * b - (float(np.dot(w, w)) - radius * radius), 0.0))))
    return None if reach >= length else p + u * max(reach, 0.0)
