"""The vision service as a process on the real broker: a recording in, fingertip poses in the marker
frame, marker and camera status, previews and a per-user calibration (started by the FSM) out."""

import base64
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from services.vision.config import VisionSettings
from services.vision.handlers import VisionService
from shared import topics
from shared.bus import Bus
from shared.camera.source import CameraStalled, RealSenseSource
from shared.commands import Command, Mode
from shared.config import REPO_ROOT, load_settings
from shared.messages import (
    Availability,
    CalibrationResult,
    CameraState,
    CameraStatus,
    FingertipPose,
    FsmState,
    Heartbeat,
    Intent,
    IntentSource,
    MarkerStatus,
    PreviewImage,
    ServiceStatus,
    TrackingState,
)
from testbed.harness import ServiceProcess, bus_env, bus_settings
from testbed.vision import scenarios as S
from tests.vision_support import error_mm, make


def vision_env(tmp_path, recording, **extra):
    return {"NOCODE_SOURCE__PATH": str(recording), "NOCODE_CALIBRATION__PROFILES_DIR": str(tmp_path / "profiles"),
            **extra}


@pytest.fixture(scope="module")
def session_recording(tmp_path_factory):
    t = S.target_grid()
    frames = S.absent(5, "start") + S.calibration(120) + S.move(S.CALIBRATION_REFERENCE, t["T6"], 20, "approach") \
        + S.hold(t["T6"], 40, "T6")
    return make(tmp_path_factory.mktemp("vision-service") / "session.db3", frames)


def test_fingertip_stream_and_calibration_over_the_bus(tmp_path, session_recording, start_service, client):
    rec = (client().watch(topics.FINGERTIP, "vision").watch(topics.MARKER, "vision").watch(topics.CAMERA, "vision")
           .watch(topics.CALIBRATION, "vision").watch(topics.PREVIEW, "vision").watch(topics.FSM_STATE, "fsm").start())
    start_service("fsm")
    start_service("vision", env=vision_env(tmp_path, session_recording.path))
    rec.wait_for(CameraStatus, lambda s: s.state is CameraState.streaming, timeout_s=30)
    rec.bus.publish(topics.INTENT, Intent(command=Command.teaching_mode, source=IntentSource.keyboard))
    rec.wait_for(FsmState, lambda s: s.mode is Mode.teaching)
    rec.bus.publish(topics.INTENT, Intent(command=Command.calibrate, slots={"name": "alice"},
                                          source=IntentSource.keyboard))
    result = rec.wait_for(CalibrationResult, timeout_s=30)
    assert result.ok and result.user == "alice" and result.samples >= 10, result
    assert (tmp_path / "profiles" / "alice.json").exists(), "the profile persists"

    rec.wait_for(CameraStatus, lambda s: s.state is CameraState.ended, timeout_s=60)
    poses = rec.of(FingertipPose)
    assert [p.frame_number for p in poses] == sorted(p.frame_number for p in poses)
    held = [p for p in poses if session_recording.frame(p.frame_number)["label"] == "T6"][8:]
    assert held and all(p.user == "alice" and p.tracking is TrackingState.tracked and p.in_target_frame
                        for p in held)
    truth = session_recording.frame(held[0].frame_number)["p_target"]
    assert max(error_mm(p.p_target, truth) for p in held) < 4.0
    assert all(p.latency_s < 1.0 for p in poses)

    marker = rec.wait_for(MarkerStatus, lambda m: m.valid)
    assert marker.views_averaged >= 1 and marker.X_camera_target[2] > 0.5
    preview = rec.wait_for(PreviewImage)
    image = cv2.imdecode(np.frombuffer(base64.b64decode(preview.jpeg_base64), np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (preview.height, preview.width, 3) == (640 * 480 // 848, 640, 3)  # 848x480, 640 wide


class StallingCamera:
    """A camera that stops delivering after a few frames, as an unplugged or starved USB camera does: the
    real recording source, whose next read then raises what RealSenseSource raises on a timeout."""

    opened = 0

    def __init__(self, settings, frames_before_stall: int):
        self.inner = RealSenseSource(settings.source, settings.filters)
        self.frames_before_stall = frames_before_stall
        self.description = self.inner.description

    def open(self):
        StallingCamera.opened += 1
        self.inner.open()
        self.intrinsics, self.serial = self.inner.intrinsics, self.inner.serial

    def frames(self):
        for i, frame in enumerate(self.inner.frames()):
            if i == self.frames_before_stall and StallingCamera.opened == 1:
                raise CameraStalled(f"{self.description}: no frame for 2 s")
            yield frame

    def close(self):
        self.inner.close()


def test_stalled_stream_is_reported_retried_and_no_stale_point_is_sent(tmp_path, broker, client):
    source = make(tmp_path / "src.db3", S.hold(S.target_grid()["T5"], 20, "T5"))
    rec = client().watch(topics.FINGERTIP, "vision").watch(topics.CAMERA, "vision").start()
    settings = load_settings(VisionSettings, source={"path": source.path, "real_time": False, "retry_s": 0.5},
                             calibration={"profiles_dir": tmp_path / "profiles"})
    bus = Bus(bus_settings(broker.files), "cell1", "vision")
    service = VisionService(settings, bus, make_source=lambda: StallingCamera(settings, frames_before_stall=8))
    service.start()
    bus.start(wait_s=10)
    try:
        stalled = rec.wait_for(CameraStatus, lambda s: s.state is CameraState.stalled, timeout_s=30)
        assert "no frame for 2 s" in stalled.detail
        rec.wait_for(CameraStatus, lambda s: s.state is CameraState.ended, timeout_s=60)
    finally:
        service.stop()
        bus.close()
    poses = rec.of(FingertipPose)
    before = [p for p in poses if p.header.seq < stalled.header.seq]
    after = [p for p in poses if p.header.seq > stalled.header.seq]
    assert [p.frame_number for p in before] == list(range(1, 9))
    assert [p.frame_number for p in after] == list(range(1, 21)), "the reopened camera starts afresh"
    assert after[0].tracking is TrackingState.tracked, "nothing is predicted across the fault"


@pytest.mark.parametrize("env,message", [
    ({"NOCODE_SOURCE__PATH": "/nowhere/missing.db3"}, "recording /nowhere/missing.db3 does not exist"),
    ({"NOCODE_MARKER__SIZE_M": "0"}, "marker.size_m: Input should be greater than 0"),
    ({"NOCODE_MARKER__DICTIONARY": "DICT_9X9_1"}, "unknown ArUco dictionary 'DICT_9X9_1'"),
    ({"NOCODE_TRACKING__MODEL_PATH": "/nowhere/hand.task"}, "/nowhere/hand.task not found"),
    ({"NOCODE_SOURCE__EXIT_AT_END": "true", "NOCODE_SOURCE__LOOP": "true"},
     "source.exit_at_end: only a recording that does not loop ends"),
])
def test_bad_start_up_is_a_clear_error(broker, session_recording, tmp_path, env, message):
    full = {**os.environ, **bus_env(broker.files), **vision_env(tmp_path, session_recording.path), **env}
    done = subprocess.run([sys.executable, "-m", "services.vision"], cwd=REPO_ROOT, env=full, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr


def test_corrupt_recording_is_a_clear_error(broker, tmp_path):
    corrupt = tmp_path / "corrupt.db3"
    corrupt.write_bytes(b"\x00garbage" * 100)
    full = {**os.environ, **bus_env(broker.files), **vision_env(tmp_path, corrupt)}
    done = subprocess.run([sys.executable, "-m", "services.vision"], cwd=REPO_ROOT, env=full, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "cannot open recording" in done.stderr


@pytest.mark.parametrize("service", ["vision", "vision_teleop"])
@pytest.mark.parametrize("exit_at_end", [True, False])
def test_a_camera_service_stops_at_the_end_of_its_recording_only_if_asked(tmp_path, broker, client, service,
                                                                           exit_at_end):
    """A headless run on a recording is done when the recording is: with source.exit_at_end the service
    exits with 0 and says so in its offline status; by default it stays up (a cell's service, which compose
    would restart and replay)."""
    recording = make(tmp_path / "short.db3", S.hold(S.target_grid()["T5"], 12, "T5"))
    rec = client().watch(topics.CAMERA, service).watch(topics.STATUS, service).watch(topics.HEARTBEAT, service).start()
    own = vision_env(tmp_path, recording.path) if service == "vision" else {"NOCODE_SOURCE__PATH": str(recording.path)}
    env = {**own, "NOCODE_SOURCE__REAL_TIME": "false", "NOCODE_HEARTBEAT_S": "0.3",
           "NOCODE_SOURCE__EXIT_AT_END": str(exit_at_end).lower()}
    process = ServiceProcess(service, broker.files, env=env).start()
    try:
        ended = rec.wait_for(CameraStatus, lambda s: s.state is CameraState.ended, timeout_s=120)
        if exit_at_end:
            assert process.process.wait(60) == 0, process.output()
            offline = rec.wait_for(ServiceStatus, lambda s: s.availability is Availability.offline)
            assert offline.detail == "finished: its work is done" and offline.header.seq > ended.header.seq
        else:
            later = rec.wait_for(Heartbeat, lambda h: h.header.seq > ended.header.seq + 3, timeout_s=30)
            assert process.process.poll() is None, process.output()
            assert not any(s.availability is Availability.offline for s in rec.of(ServiceStatus)), later
    finally:
        process.stop()
