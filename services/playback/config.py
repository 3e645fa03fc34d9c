from __future__ import annotations

from pydantic import BaseModel, Field

from shared.config import REPO_ROOT, RepoPath, ServiceSettings


class Limits(BaseModel):
    """What 100 % means for the voice's percent slots, and the ranges a GUI value must lie in."""

    max_speed_mps: float = Field(0.25, gt=0, le=1.0)
    max_acceleration_mps2: float = Field(1.2, gt=0, le=5.0)
    max_blend_m: float = Field(0.05, ge=0, le=0.05)


class ToolPolicy(BaseModel):
    orientation: str = Field("normal", pattern="^(normal|finger)$", description=(
        "normal: tool axis into the table (along -z of the target frame); finger: along the taught finger "
        "direction"))
    approach_m: float = Field(0.05, ge=0, le=0.3, description="Start and end this far above the path.")
    lift_m: float = Field(0.03, ge=0, le=0.3, description="Lift between objects (not between two points).")
    X_flange_tcp: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    transfer_speed_mps: float = Field(0.25, gt=0, le=1.0, description="From where the robot is to the approach.")
    transfer_acceleration_mps2: float = Field(1.0, gt=0, le=5.0)


class PlaybackSettings(ServiceSettings):
    service = "playback"

    database: RepoPath = Field(REPO_ROOT / "build" / "programs.db")
    calibration: RepoPath = Field(REPO_ROOT / "config" / "robot_calibration.yaml",
                                  description="Hand-eye result: X_base_target comes from here.")
    code_dir: RepoPath = Field(REPO_ROOT / "build" / "programs", description="Robot code is written below here.")
    limits: Limits = Field(default_factory=Limits)
    tool: ToolPolicy = Field(default_factory=ToolPolicy)
