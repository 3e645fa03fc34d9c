from __future__ import annotations

from pydantic import BaseModel, Field

from shared.config import REPO_ROOT, RepoPath, ServiceSettings


class SafetyLimits(BaseModel):
    """Enforced by the bridge whatever the robot's own settings are: a command outside them is refused."""

    workspace_min: tuple[float, float, float] = (-1.2, -1.2, 0.0)  # TCP box in the base frame, m
    workspace_max: tuple[float, float, float] = (1.2, 1.2, 1.3)
    max_tcp_speed_mps: float = Field(0.5, gt=0, le=3.0)
    max_acceleration_mps2: float = Field(3.0, gt=0, le=15.0)
    max_servo_step_m: float = Field(0.02, gt=0, le=0.2, description="Farthest a servo target may lie from the TCP.")
    max_joint_speed_rads: float = Field(1.0, gt=0, le=3.2, description="Fastest joint jog.")
    watchdog_s: float = Field(0.25, ge=0.02, le=5.0, description="A servo/jog stream quiet this long stops.")


class UrBackendConfig(BaseModel):
    host: str = "127.0.0.2"
    connect_timeout_s: float = Field(3.0, gt=0, le=60)


class RobotBridgeSettings(ServiceSettings):
    service = "robot_bridge"

    backend: str = Field("ur_rtde", description="A name registered in services/robot_bridge/backend.py BACKENDS.")
    ur: UrBackendConfig = Field(default_factory=UrBackendConfig)
    safety: SafetyLimits = Field(default_factory=SafetyLimits)
    state_rate_hz: float = Field(25.0, ge=1, le=125)
    reconnect_s: float = Field(2.0, gt=0, le=60)
    estop_latch_dir: RepoPath = Field(REPO_ROOT / "build" / "robot_bridge", description=(
        "Where an emergency stop is kept (<cell>.estop) until reset_stop: a bridge that restarts comes up "
        "stopped, not ready to move."))
