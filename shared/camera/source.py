"""Camera sources. One code path for a live RealSense and a recording: rs.pipeline, post-processing,
alignment of depth to colour. Intrinsics, depth scale and extrinsics always come from the device/file.

A frame's colour is handed on at once; its depth is filtered (shared/camera/postprocess.py, the SDK's
decimation and hole filling row by row; the SDK's blocks for the other filters) and aligned to colour
(shared/camera/align.py; rs.align on the whole image only for lenses that mapping does not model) where it
is read. Nothing runs beside the hand tracker: its model uses both cores, and measured here it takes three
times as long when one of them is busy."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from typing import Protocol

import numpy as np
import pyrealsense2 as rs

from shared.camera.align import AlignedDepth, DepthToColor, UnsupportedDistortion
from shared.camera.config import FilterConfig, SourceConfig, SourceKind
from shared.camera.geometry import Intrinsics
from shared.camera.postprocess import FilteredDepth


class CameraError(RuntimeError):
    """The camera or recording cannot be used (missing, corrupt, unplugged); the message says which."""


class CameraStalled(CameraError):
    """No frame within the timeout."""


@dataclass
class Frame:
    number: int
    stamp_s: float  # camera timestamp
    received_s: float  # time.perf_counter() when the frameset arrived, for latency
    color: np.ndarray  # RGB, H x W x 3
    depth_scale: float  # metres per depth unit
    make_depth: Callable[[], AlignedDepth | np.ndarray] = field(repr=False)  # see `depth`
    _make_s: float = field(default=0.0, repr=False)
    _depth: AlignedDepth | np.ndarray | None = field(default=None, repr=False)

    @property
    def depth(self) -> AlignedDepth | np.ndarray:
        """uint16 depth image aligned to colour, 0 = no data (read with `shape` and `[rows, cols]`)."""
        if self._depth is None:
            t0 = time.perf_counter()
            self._depth = self.make_depth()
            self._make_s = time.perf_counter() - t0
        return self._depth

    @property
    def filter_s(self) -> float:
        """Post-processing time so far (with rows filtered as they are read); 0 while the depth was not read."""
        return self._make_s + getattr(self._depth, "filter_s", 0.0)


class CameraSource(Protocol):
    intrinsics: Intrinsics  # of the colour stream, which depth is aligned to
    description: str

    def open(self) -> None: ...

    def frames(self) -> Iterator[Frame]:
        """Frames until the end of a recording; raises CameraError when the camera fails."""

    def close(self) -> None: ...


def _intrinsics(profile: rs.video_stream_profile) -> Intrinsics:
    i = profile.get_intrinsics()
    return Intrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy)


def start_playback(pipeline: rs.pipeline, config: rs.config, real_time: bool) -> rs.pipeline_profile:
    """Start a recording's playback from its first frame. Not in real time: the device is switched before
    the pipeline starts it (pipeline.start plays the device config.resolve made), so no frame plays at the
    recording's pace first. Pausing after the start did not do that: a process starved for a moment there
    had frames queued that the rewind then played again (frames 8, 8, 1, 2, … after a 0.5 s delay)."""
    if not real_time:
        config.resolve(rs.pipeline_wrapper(pipeline)).get_device().as_playback().set_real_time(False)
    return pipeline.start(config)


class DepthPostProcessing:
    def __init__(self, cfg: FilterConfig):
        # what postprocess.py does row by row, the same values; the other filters need the SDK's blocks
        self.by_rows = cfg.decimation in (1, 2) and not (cfg.spatial or cfg.temporal)
        self.blocks = []
        if cfg.decimation > 1:
            decimation = rs.decimation_filter()
            decimation.set_option(rs.option.filter_magnitude, cfg.decimation)
            self.blocks.append(decimation)
        if cfg.spatial or cfg.temporal:
            self.blocks.append(rs.disparity_transform(True))
            if cfg.spatial:
                self.blocks.append(rs.spatial_filter())
            if cfg.temporal:
                self.blocks.append(rs.temporal_filter())
            self.blocks.append(rs.disparity_transform(False))
        if cfg.hole_filling:
            self.blocks.append(rs.hole_filling_filter())

    def process(self, frames: rs.frame) -> rs.frameset:
        """Filters the depth inside a frameset; the colour frame passes through untouched."""
        for block in self.blocks:
            frames = block.process(frames)
        return frames.as_frameset()


class RealSenseSource:
    def __init__(self, source: SourceConfig, filters: FilterConfig):
        self.cfg = source
        self.filters = filters
        self.pipeline: rs.pipeline | None = None
        self.intrinsics: Intrinsics | None = None
        self.description = (f"recording {source.path}" if source.kind is SourceKind.recording
                            else f"RealSense {source.serial or '(first found)'}")

    def open(self) -> None:
        config = rs.config()
        if self.cfg.kind is SourceKind.recording:
            path = self.cfg.path
            if not path.is_file():
                raise CameraError(f"recording {path} does not exist")
            config.enable_device_from_file(str(path), repeat_playback=self.cfg.loop)
        else:
            if self.cfg.serial:
                config.enable_device(self.cfg.serial)
            config.enable_stream(rs.stream.color, *self.cfg.color_size, rs.format.rgb8, self.cfg.fps)
            config.enable_stream(rs.stream.depth, *self.cfg.depth_size, rs.format.z16, self.cfg.fps)
        pipeline = rs.pipeline()
        try:
            if self.cfg.kind is SourceKind.recording:
                profile = start_playback(pipeline, config, self.cfg.real_time)
            else:
                profile = pipeline.start(config)
        except RuntimeError as exc:
            raise CameraError(f"cannot open {self.description}: {exc}") from None
        device = profile.get_device()
        try:
            color = profile.get_stream(rs.stream.color).as_video_stream_profile()
            profile.get_stream(rs.stream.depth)
        except RuntimeError:
            pipeline.stop()
            raise CameraError(f"{self.description} has no colour and depth streams") from None
        self.intrinsics = _intrinsics(color)
        self.depth_scale = device.first_depth_sensor().get_depth_scale()
        self.serial = device.get_info(rs.camera_info.serial_number)
        self.pipeline = pipeline
        self.playback = device.as_playback() if self.cfg.kind is SourceKind.recording else None
        self.post = DepthPostProcessing(self.filters)
        self.align = rs.align(rs.stream.color)
        self._mapping: DepthToColor | None = None
        self._whole_image = False  # rs.align on every frame: a lens DepthToColor does not model

    def frames(self) -> Iterator[Frame]:
        if self.pipeline is None:
            self.open()
        timeout_ms = int(self.cfg.timeout_s * 1000)
        while True:
            try:
                ok, frameset = self.pipeline.try_wait_for_frames(timeout_ms)
            except RuntimeError as exc:
                raise CameraError(f"{self.description}: {exc}") from None
            if not ok:
                if self.playback is not None:
                    if self.playback.current_status() == rs.playback_status.stopped:
                        return  # end of the recording
                    # late, not lost (a starved process): reopening it, as a lost camera is, would play it again
                    # from its first frame
                    continue
                raise CameraStalled(f"{self.description}: no frame for {self.cfg.timeout_s:g} s")
            yield self._frame(frameset, time.perf_counter())

    def _frame(self, frameset: rs.composite_frame, received: float) -> Frame:
        frameset.keep()  # its depth is read later: held past the pipeline's own frame
        color = frameset.get_color_frame()
        return Frame(number=color.get_frame_number(), stamp_s=color.get_timestamp() / 1000.0, received_s=received,
                     color=np.asanyarray(color.get_data()), depth_scale=self.depth_scale,
                     make_depth=partial(self._aligned_depth, frameset))

    def _aligned_depth(self, frameset: rs.composite_frame) -> AlignedDepth | np.ndarray:
        if self._mapping is None and not self._whole_image:  # the filtered stream's geometry, once
            self._mapping = self._depth_to_color(self.post.process(frameset))
            self._whole_image = self._mapping is None
        if self._whole_image:
            return np.asanyarray(self.align.process(self.post.process(frameset)).get_depth_frame().get_data())
        if self.post.by_rows:  # filtered where it is read (shared/camera/postprocess.py)
            raw = np.asanyarray(frameset.get_depth_frame().get_data())  # the kept frameset holds it
            depth = FilteredDepth(raw, self.filters.decimation, self.filters.hole_filling)
            if depth.shape == self._mapping.depth_size[::-1]:
                return AlignedDepth(depth, self._mapping)
            self.post.by_rows = False  # a size the SDK rounds otherwise (it pads to multiples of 4): its blocks
        # a copy (200 kB): the processed frame goes back to its pool at once
        return AlignedDepth(np.array(self.post.process(frameset).get_depth_frame().get_data()), self._mapping)

    def _depth_to_color(self, frames: rs.composite_frame) -> DepthToColor | None:
        depth = frames.get_depth_frame().get_profile().as_video_stream_profile()
        color = frames.get_color_frame().get_profile().as_video_stream_profile()
        try:
            return DepthToColor(depth.get_intrinsics(), color.get_intrinsics(), depth.get_extrinsics_to(color),
                                self.depth_scale)
        except UnsupportedDistortion:
            return None

    def close(self) -> None:
        if self.pipeline is not None:
            try:
                self.pipeline.stop()
            except RuntimeError:
                pass
            self.pipeline = None
