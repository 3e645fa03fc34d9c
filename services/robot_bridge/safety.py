"""Checks the bridge applies to every command before a backend sees it; they hold for every robot."""

from __future__ import annotations

import numpy as np

from services.robot_bridge.config import SafetyLimits
from shared.messages import Jog, JogJoint, MovePath, MoveTo, Pose6, ServoTo, Twist6


class Refusal(ValueError):
    """Why a command was not sent to the robot."""


def _in_box(limits: SafetyLimits, pose: Pose6, what: str) -> None:
    p = np.asarray(pose[:3])
    lo, hi = np.asarray(limits.workspace_min), np.asarray(limits.workspace_max)
    if np.any(p < lo) or np.any(p > hi):
        raise Refusal(f"{what} {np.round(p, 4).tolist()} m is outside the workspace box "
                      f"{list(limits.workspace_min)}..{list(limits.workspace_max)}")


def _speed(limits: SafetyLimits, speed: float, acceleration: float) -> None:
    if speed > limits.max_tcp_speed_mps:
        raise Refusal(f"speed {speed:g} m/s is above the limit of {limits.max_tcp_speed_mps:g} m/s")
    if acceleration > limits.max_acceleration_mps2:
        raise Refusal(f"acceleration {acceleration:g} m/s² is above the limit of {limits.max_acceleration_mps2:g}")


def check(limits: SafetyLimits, action, tcp_pose: Pose6 | None, servo_target: Pose6 | None = None,
          periods: int = 1) -> None:
    """Refuse what breaks a limit; `servo_target`: the running servo stream's last target, `periods` of the
    stream before this one (more than one when the targets between were replaced unsent)."""
    if isinstance(action, MovePath):
        _speed(limits, action.speed_mps, action.acceleration_mps2)
        for i, wp in enumerate(action.waypoints):
            _in_box(limits, wp.pose, f"waypoint {i}")
    elif isinstance(action, MoveTo):
        _speed(limits, action.speed_mps, action.acceleration_mps2)
        _in_box(limits, action.pose, "target")
    elif isinstance(action, ServoTo):
        _in_box(limits, action.pose, "servo target")
        if tcp_pose is not None:
            step = float(np.linalg.norm(np.subtract(action.pose[:3], tcp_pose[:3])))
            if step > limits.max_servo_step_m:
                raise Refusal(f"servo target {step * 1000:.0f} mm from the TCP (limit "
                              f"{limits.max_servo_step_m * 1000:.0f} mm): the stream jumped")
        if servo_target is not None:  # the speed the stream asks for: one target to the next, per period
            step = float(np.linalg.norm(np.subtract(action.pose[:3], servo_target[:3])))
            if step / (action.period_s * periods) > limits.max_tcp_speed_mps * 1.5:
                raise Refusal("servo target asks for more than the maximum TCP speed")
    elif isinstance(action, JogJoint):
        fastest = float(np.max(np.abs(action.speeds)))
        if fastest > limits.max_joint_speed_rads:
            raise Refusal(f"joint speed {fastest:g} rad/s is above the limit of {limits.max_joint_speed_rads:g} rad/s")
    elif isinstance(action, Jog):
        speed = float(np.linalg.norm(action.twist[:3]))
        if speed > limits.max_tcp_speed_mps:
            raise Refusal(f"jog speed {speed:g} m/s is above the limit of {limits.max_tcp_speed_mps:g} m/s")
        _speed(limits, 0.0, action.acceleration_mps2)


def leaving_box(limits: SafetyLimits, tcp_pose: Pose6, tcp_speed: Twist6, horizon_s: float = 0.15) -> bool:
    """A jog that would cross the box within the horizon is stopped before it does."""
    p = np.asarray(tcp_pose[:3]) + np.asarray(tcp_speed[:3]) * horizon_s
    return bool(np.any(p < limits.workspace_min) or np.any(p > limits.workspace_max))
