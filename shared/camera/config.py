"""Settings both camera services share: the source (a RealSense or a recording), depth post-processing,
hand tracking and the annotated preview."""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from shared.config import REPO_ROOT, RepoPath


class SourceKind(StrEnum):
    live = "live"
    recording = "recording"


class SourceConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: SourceKind = SourceKind.recording
    serial: str = Field("", description="Live: the camera's serial number ('' = the first one found).")
    path: RepoPath | None = Field(None, description="Recording: a .db3 or .bag file.")
    real_time: bool = Field(True, description="Recording: play at the recorded pace (False: as fast as we go).")
    loop: bool = Field(False, description="Recording: start again at the end instead of ending the stream.")
    exit_at_end: bool = Field(False, description=(
        "Recording: once it has ended (camera state `ended` published) the service stops and exits with 0, its "
        "status offline: for a headless run that processes a recording and is done. False: it stays up, as a "
        "cell's service does (compose restarts one that exits, and the recording would play again)."))
    color_size: tuple[int, int] = (848, 480)
    depth_size: tuple[int, int] = (848, 480)
    fps: int = Field(30, ge=6, le=90)
    timeout_s: float = Field(2.0, gt=0, description="No frame for this long: the stream has stalled.")
    retry_s: float = Field(2.0, gt=0, description="Wait before reopening a lost camera.")

    @model_validator(mode="after")
    def _recording_needs_a_path(self):
        if self.kind is SourceKind.recording and self.path is None:
            raise ValueError("source.path is required for a recording source")
        if self.exit_at_end and (self.kind is not SourceKind.recording or self.loop):
            raise ValueError("source.exit_at_end: only a recording that does not loop ends")
        return self


class FilterConfig(BaseModel):
    """RealSense depth post-processing, in the SDK's recommended order."""

    model_config = ConfigDict(extra="forbid")
    decimation: int = Field(2, ge=1, le=8, description="1 = full 848x480; 2 halves the work (measured in bench).")
    spatial: bool = Field(False, description="Edge-preserving smoothing; measured here to pull the thin finger's "
                                             "depth toward the table by 3-5 mm, and 4 ms a frame.")
    temporal: bool = Field(False, description="Averages depth over frames; measured (make bench-e2e) to smear a "
                                              "moving finger's depth: traced paths read 5-7 mm low with it.")
    hole_filling: bool = True


class TrackingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    model_path: RepoPath = REPO_ROOT / "build" / "models" / "hand_landmarker.task"
    min_detection_confidence: float = Field(0.5, ge=0, le=1)
    min_tracking_confidence: float = Field(0.5, ge=0, le=1)
    max_predicted_frames: int = Field(6, ge=0, le=60, description="Kalman bridges dropouts up to this long.")
    min_cutoff_hz: float = Field(0.5, gt=0, le=30, description="One Euro: the cut-off of a point held still.")
    beta: float = Field(300.0, ge=0, le=10000, description=(
        "One Euro: the cut-off's rise per m/s (300: 30 Hz at 0.1 m/s, where a 5-frame average lagged 5 mm)."))
    d_cutoff_hz: float = Field(0.3, gt=0, le=30, description="One Euro: the cut-off of the speed estimate.")
    normal: tuple[float, float, float] | None = Field(None, description=(
        "One Euro's (min_cutoff_hz, beta, d_cutoff_hz) along the third axis of the frame the point is smoothed "
        "in: the table's normal when the caller gives the table's axes (the teaching camera, once it sees the "
        "marker), else the camera's depth axis. Depth noise goes mostly along it, and motion on a table mostly "
        "across it, so it can be smoothed harder without lagging a path traced on the table. None: as the "
        "other two axes."))
    border_px: float = Field(12.0, ge=0, le=200, description=(
        "A fingertip or its joint (landmarks 8, 7) this close to the image edge, or beyond it, is lost: "
        "MediaPipe goes on placing landmarks of a finger that left the image, confidently and wrongly."))
    min_hand_score: float = Field(0.6, ge=0, le=1, description="A hand MediaPipe scores lower is lost.")
    roi: tuple[float, float, float, float] | None = Field(None, description=(
        "The part of the colour image where the hand tracker looks for a hand, as fractions (x0, y0, x1, y1); "
        "unset: the centred square. Its palm detector works on the region shrunk to 192x192 px, so a smaller "
        "region finds smaller (farther) hands; aim the camera so the work area is inside it. The 'landmarks' "
        "tracker follows a hand it found over the whole image."))
    tracker: Literal["landmarks", "mediapipe"] = Field("landmarks", description=(
        "'landmarks': MediaPipe finds the hand, then its landmark model runs on LiteRT on both cores, on the "
        "rectangle the last landmarks give (as MediaPipe's VIDEO mode does): 9-13 ms a frame on a 2-core "
        "machine, against 18-26 ms in MediaPipe, with the same landmarks. 'mediapipe': MediaPipe alone."))
    threads: int = Field(2, ge=1, le=16, description="CPU threads of the 'landmarks' tracker's model.")
    landmark_model: Literal["full", "lite"] = Field("full", description=(
        "The 'landmarks' tracker's model, both from the same MediaPipe wheel: 'lite' takes 6 ms a frame on "
        "two cores here against 11 ms for 'full'."))

    @field_validator("roi")
    @classmethod
    def _roi_inside_image(cls, v):
        if v is not None and not (0 <= v[0] < v[2] <= 1 and 0 <= v[1] < v[3] <= 1):
            raise ValueError("roi is (x0, y0, x1, y1) with 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1")
        return v


class PreviewConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    rate_hz: float = Field(5.0, ge=0, le=30, description="0 disables the annotated preview.")
    width: int = Field(640, ge=160, le=1920)
    jpeg_quality: int = Field(70, ge=10, le=100)
