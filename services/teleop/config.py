"""Settings of the teleoperation service (config/teleop.yaml; NOCODE_<FIELD> overrides, nested with __).
SI units: m, rad, s."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from shared.config import ServiceSettings

Row = tuple[float, float, float]


class Mapping(BaseModel):
    """How the teleoperation camera's axes map to the robot base: p_base = R_base_teleopcam @ p_teleopcam.

    The default is a camera beside the robot looking at the user, who stands in front of the robot facing it
    (base x toward the user, z up): camera x (image right, the user's left) = −y_base, camera y (image down)
    = −z_base, camera z (toward the user) = +x_base. So the hand to the user's right moves the TCP to the
    user's right, up moves it up, toward the robot moves it away from the user."""

    model_config = ConfigDict(extra="forbid")
    R_base_teleopcam: tuple[Row, Row, Row] = ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0))

    @field_validator("R_base_teleopcam")
    @classmethod
    def _a_rotation(cls, v):
        R = np.array(v, float)
        if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.isclose(np.linalg.det(R), 1.0, atol=1e-6)):
            raise ValueError("R_base_teleopcam must be a rotation matrix (orthonormal rows, determinant +1)")
        return v


class PositionLaw(BaseModel):
    """TCP target = TCP at lock + gain × the mapped hand offset (rotation: about the base axes)."""

    model_config = ConfigDict(extra="forbid")
    gain: float = Field(1.0, gt=0, le=10, description="Robot metres per hand metre.")
    rotation_gain_rad_per_m: float = Field(6.0, gt=0, le=50, description="Rotation mode: rad per hand metre.")
    dead_zone_m: float = Field(0.002, ge=0, le=0.05, description="Hand offsets shorter than this are still.")


class RateLaw(BaseModel):
    """Like a joystick: a hand outside the dead-zone box drives the TCP velocity by its distance beyond it."""

    model_config = ConfigDict(extra="forbid")
    box_half_m: float = Field(0.02, ge=0, le=0.2, description="Half edge of the dead-zone box around the lock.")
    speed_per_m: float = Field(2.0, gt=0, le=20, description="TCP m/s per hand metre beyond the box.")
    angular_per_m: float = Field(8.0, gt=0, le=50, description="Rotation mode: rad/s per hand metre beyond it.")
    jog_acceleration_mps2: float = Field(1.0, gt=0, le=3.0, description="Also the braking when the hand stops.")


class JointMode(BaseModel):
    """"joint N": the hand's offset along `drive_teleopcam` turns joint N, rate-wise, beyond the box."""

    model_config = ConfigDict(extra="forbid")
    drive_teleopcam: Row = Field((-1.0, 0.0, 0.0), description="Default: toward the user's right.")
    rad_per_s_per_m: float = Field(5.0, gt=0, le=50)
    max_speed_rads: float = Field(0.5, gt=0, le=1.0)
    acceleration_rads2: float = Field(1.0, gt=0, le=5.0)


class Limits(BaseModel):
    """Kept below the robot bridge's own limits, so the bridge never has to refuse a teleop target."""

    model_config = ConfigDict(extra="forbid")
    max_speed_mps: float = Field(0.15, gt=0, le=0.5)
    max_angular_speed_rads: float = Field(0.6, gt=0, le=2.0)
    max_lead_m: float = Field(0.015, gt=0, le=0.1, description=(
        "The position servoed to is never farther than this from the TCP the robot last reported: a robot "
        "that falls behind (the speed slider, a reduced mode, a busy simulator) is waited for, not sent a "
        "target the bridge refuses as a jump (its max_servo_step_m). A target already farther (a report from "
        "before the robot went on) slows or holds, never steps back."))
    robot_state_max_age_s: float = Field(0.5, gt=0, le=5.0, description=(
        "A robot state older than this (the bridge reports 25 times a second) says too little about where the "
        "TCP is now: the servo target is held where it is until a newer one comes."))


class HandFilter(BaseModel):
    """One Euro filter per axis (Casiez et al.: little lag when moving, little jitter when still) and the
    rejection of one-frame jumps of the landmark (a mis-detection)."""

    model_config = ConfigDict(extra="forbid")
    min_cutoff_hz: float = Field(1.0, gt=0, le=30)
    beta: float = Field(20.0, ge=0, le=1000, description="Cut-off rise per m/s of hand speed.")
    d_cutoff_hz: float = Field(1.0, gt=0, le=30)
    jump_m: float = Field(0.06, gt=0, le=1.0, description="A frame this far from the last one is a mis-detection.")
    jump_frames: int = Field(3, ge=1, le=30, description="So many jumps in a row: the hand is lost.")


class TeleopSettings(ServiceSettings):
    service = "teleop"

    law: Literal["position", "rate"] = Field(
        "position", description="position: the hand places the TCP (chosen by make bench-teleop); rate: a joystick.")
    mapping: Mapping = Field(default_factory=Mapping)
    position: PositionLaw = Field(default_factory=PositionLaw)
    rate: RateLaw = Field(default_factory=RateLaw)
    joint: JointMode = Field(default_factory=JointMode)
    limits: Limits = Field(default_factory=Limits)
    filter: HandFilter = Field(default_factory=HandFilter)
    stream_hz: float = Field(125.0, ge=10, le=500, description="Servo targets per second: the controller's rate.")
    jog_hz: float = Field(30.0, ge=5, le=125, description="Jog (rate law, joints) commands per second.")
    servo_lookahead_s: float = Field(0.05, ge=0.03, le=0.2)
    servo_gain: float = Field(500.0, ge=100, le=2000)
    # The robot stops by itself soon after the last palm: the position law holds the last target (reached
    # within a frame), the rate law and joints drive no speed after hold_s. Unlocked after stall_s: on a busy
    # machine the camera's frames come with gaps of several tenths of a second, which must not end a session.
    hold_s: float = Field(0.1, gt=0, le=1.0, description="A palm position older than this drives no speed "
                                                          "(rate law, joints): the robot slows to a stop.")
    stall_s: float = Field(1.0, gt=0, le=5.0, description="No palm position for this long: stopped, unlocked, "
                                                           "the FSM told (hand_lost).")
    status_hz: float = Field(10.0, gt=0, le=30)
