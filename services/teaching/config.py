from __future__ import annotations

from pydantic import BaseModel, Field

from shared.config import REPO_ROOT, RepoPath, ServiceSettings


class TakePoint(BaseModel):
    frames: int = Field(10, ge=1, le=120, description="Stable tracked frames averaged into one point.")
    stable_mm: float = Field(3.0, gt=0, le=50, description="Every averaged frame within this of their mean.")
    timeout_s: float = Field(3.0, gt=0, le=30)
    max_move_mm: float = Field(20.0, gt=0, le=500, description=(
        "A take whose fingertip goes this far from where it was when 'take point' was said, before it holds "
        "still, is refused: the finger went on to another spot, and that spot is not the one meant."))


class SplineProcessing(BaseModel):
    outlier_mm: float = Field(4.0, gt=0, description="A frame this far from its neighbours' median is dropped.")
    smoothing_frames: int = Field(9, ge=3, le=61, description="Savitzky-Golay window (odd).")
    tolerance_mm: float = Field(0.5, ge=0.05, le=20, description="Ramer-Douglas-Peucker tolerance.")
    min_frames: int = Field(5, ge=2)
    max_unseen_mm: float = Field(10.0, gt=0, le=500, description=(
        "A spline in which the fingertip moved this far between two frames with frames missed between them "
        "(the camera or a busy computer dropped them) is refused: the robot would cut straight across a part "
        "of the path nobody saw."))


class TeachingSettings(ServiceSettings):
    service = "teaching"

    database: RepoPath = Field(REPO_ROOT / "build" / "programs.db")
    name_prefix: str = Field("program", pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$")
    take_point: TakePoint = Field(default_factory=TakePoint)
    spline: SplineProcessing = Field(default_factory=SplineProcessing)
    history_s: float = Field(5.0, gt=0, le=30, description=(
        "Recent frames kept: a command that arrives late still starts at the time it was given."))
    interrupt_after_s: float = Field(1.0, ge=0, le=10, description=(
        "Tracking lost this long while recording interrupts the spline; an 'end' given before the loss keeps it."))
