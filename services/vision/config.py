"""Settings of the vision service (config/vision.yaml; NOCODE_<FIELD> overrides, nested with __)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from shared.camera.config import FilterConfig, PreviewConfig, SourceConfig, TrackingConfig
from shared.config import REPO_ROOT, RepoPath, ServiceSettings


class MarkerConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    dictionary: str = "DICT_4X4_50"
    marker_id: int = Field(0, ge=0)
    size_m: float = Field(0.10, gt=0, le=2.0, description="Edge length of the black square.")
    hold_s: float = Field(10.0, ge=0, description="Keep the averaged pose this long after the marker was last seen "
                                                 "(the camera is static; calibrating on the marker hides it).")
    average_views: int = Field(30, ge=1, le=1000)

    @field_validator("dictionary")
    @classmethod
    def _known_dictionary(cls, v: str) -> str:
        import cv2

        if not v.startswith("DICT_") or not hasattr(cv2.aruco, v):
            raise ValueError(f"unknown ArUco dictionary {v!r} (e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250)")
        return v


class FingerModel(BaseModel):
    """The fingertip as services/vision/apex.py models it."""

    model_config = ConfigDict(extra="forbid")
    radius_m: float = Field(0.008, gt=0, le=0.02, description=(
        "Half the finger's thickness: the apex lies this far below the top the depth camera sees "
        "(the calibration corrects what differs for a user)."))
    beyond_tip: float = Field(0.4, ge=0, le=2, description=(
        "Without a colour edge: the apex this many landmark 7-8 lengths beyond landmark 8."))
    offset_frames: int = Field(9, ge=1, le=15, description=(
        "The apex's place along the finger is the median of this many frames' (1: each frame's own). "
        "Chosen on the tuning hands in varied cells: static jitter, worst target, 1: 0.49, 5: 0.36, 9: 0.28 mm."))
    min_contrast: float = Field(20.0, ge=0, le=255, description=(
        "Colour difference (RGB levels) between finger and background below which no edge is looked for."))


class CalibrationConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    reference_target: tuple[float, float, float] = Field((0.0, -0.05, 0.0), description=(
        "Where the fingertip is held while calibrating, in the marker frame (m). Default: the middle of the "
        "marker's edge nearest the user (a 10 cm marker): the hand then covers neither the marker nor the "
        "edge the fingertip is found against."))
    duration_s: float = Field(1.0, gt=0, le=30)
    min_samples: int = Field(10, ge=1)
    max_distance_m: float = Field(0.03, gt=0, description="Samples farther from the reference are not the "
                                                          "fingertip held on it, and are left out.")
    profiles_dir: RepoPath = REPO_ROOT / "build" / "profiles"
    user: str = Field("default", pattern=r"^[a-zA-Z0-9_-]{1,64}$")


class VisionSettings(ServiceSettings):
    service = "vision"

    source: SourceConfig = Field(default_factory=lambda: SourceConfig(
        path=REPO_ROOT / "build" / "recordings" / "demo.db3"))
    filters: FilterConfig = Field(default_factory=FilterConfig)
    marker: MarkerConfig = Field(default_factory=MarkerConfig)
    tracking: TrackingConfig = Field(default_factory=TrackingConfig)
    finger: FingerModel = Field(default_factory=FingerModel)
    calibration: CalibrationConfig = Field(default_factory=CalibrationConfig)
    preview: PreviewConfig = Field(default_factory=PreviewConfig)
