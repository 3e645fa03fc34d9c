"""The camera thread both vision services run: open the source, hand every frame on, report the camera's
state, reopen it after a fault."""

from __future__ import annotations

import gc
import logging
import threading
from collections.abc import Callable

from shared.camera.config import FilterConfig, SourceConfig, SourceKind, TrackingConfig
from shared.camera.source import CameraError, CameraSource, CameraStalled, RealSenseSource
from shared.config import ConfigError
from shared.messages import CameraState

log = logging.getLogger(__name__)


def vec(a) -> tuple[float, float, float] | None:
    return None if a is None else tuple(float(x) for x in a)


def check_source(source: SourceConfig, filters: FilterConfig, tracking: TrackingConfig) -> None:
    """Fail at start, clearly, on what can be checked without the camera."""
    if source.kind is SourceKind.recording and not source.path.is_file():
        raise ConfigError(f"source.path: recording {source.path} does not exist "
                          "(make recordings generates the demo's; or record one with python -m services.vision.record)")
    if not tracking.model_path.is_file():
        raise ConfigError(f"tracking.model_path: {tracking.model_path} not found: run `make setup`")
    if source.kind is SourceKind.recording:
        probe = RealSenseSource(source, filters)
        try:
            probe.open()  # a corrupt file is a configuration error, not a camera to wait for
        except CameraError as exc:
            raise ConfigError(f"source.path: {exc}") from None
        finally:
            probe.close()


def spare_frames_full_collections() -> None:
    """Everything allocated so far (modules, models, the pipeline) moved out of the garbage collector's
    reach. Why: a full collection walks every object it tracks, ~100 000 once the hand models are loaded,
    and one took 55-82 ms, two camera periods, in the middle of a frame (measured in a 6 s recording's
    pipeline); objects frozen here are never walked again."""
    gc.collect()
    gc.freeze()


class CameraLoop:
    """Opens a source, feeds each frame to `on_frame`, reports the camera's state, reopens it after a fault."""

    def __init__(self, make_source: Callable[[], CameraSource], retry_s: float, report: Callable[..., None],
                 on_frame: Callable, on_open: Callable[[CameraSource], None]):
        self.make_source, self.retry_s, self.report = make_source, retry_s, report
        self.on_frame, self.on_open = on_frame, on_open
        self.stopping = threading.Event()
        self.ended = threading.Event()  # the recording played to its end
        self.thread = threading.Thread(target=self._run, name="camera", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        self.stopping.set()
        self.thread.join(10)

    def _run(self) -> None:
        while not self.stopping.is_set():
            source = self.make_source()
            try:
                self.report(CameraState.starting, source.description)
                source.open()
                self.on_open(source)
                spare_frames_full_collections()
                self.report(CameraState.streaming, source.description)
                for frame in source.frames():
                    if self.stopping.is_set():
                        return
                    self.on_frame(source, frame)
                self.report(CameraState.ended, f"{source.description}: end of the recording")
                self.ended.set()
                return
            except CameraError as exc:
                log.warning("%s; retrying in %g s", exc, self.retry_s)
                self.report(CameraState.stalled if isinstance(exc, CameraStalled) else CameraState.disconnected,
                            str(exc))
            finally:
                source.close()
            self.stopping.wait(self.retry_s)
