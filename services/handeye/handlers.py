"""The hand-eye procedure over the bus: plan views around the board, move there through the robot bridge,
take a still, detect board and target; then every cv2.calibrateHandEye method, the chosen camera-to-TCP
transform and base-to-target, saved atomically to config/robot_calibration.yaml and published."""

from __future__ import annotations

import logging
import os
import threading
import time
from datetime import UTC, datetime

import numpy as np
import yaml

from services.handeye import calibration, planning
from services.handeye.cameras import CameraUnavailable, RealSenseStillCamera, SimStillCamera
from services.handeye.config import HandEyeSettings
from services.handeye.detect import BoardDetector, MarkerDetector
from shared import topics
from shared.bus import Bus
from shared.commands import Command, Mode, ServiceEvent
from shared.messages import (
    HandEyeMethod,
    HandEyeResult,
    HandEyeStart,
    ModeCommand,
    MoveTo,
    ResetStop,
    RobotOutcome,
    RobotState,
    SafetyState,
    StopMotion,
)
from shared.mode_service import ModeService
from shared.poses import to_matrix, to_pose
from shared.robot_client import RobotClient

log = logging.getLogger(__name__)


class Aborted(Exception):
    pass


class Failed(Exception):
    pass


class HandEyeService(ModeService):
    mode = Mode.robot_calibration

    def __init__(self, settings: HandEyeSettings, bus: Bus):
        super().__init__(bus)
        self.settings = settings
        c = settings.camera
        self.camera = (SimStillCamera(bus, c.sim_capture_timeout_s) if c.source == "sim"
                       else RealSenseStillCamera(c.serial, c.capture_timeout_s))
        b, t = settings.board, settings.target
        self.board = BoardDetector(b.dictionary, b.squares, b.square_m, b.marker_m)
        self.marker = MarkerDetector(t.dictionary, t.marker_id, t.size_m)
        self.robot = RobotClient(bus)
        self.abort = threading.Event()
        self.abort_reason = "stopped by the user"
        self.worker: threading.Thread | None = None
        self.from_fsm = False
        bus.subscribe(topics.HANDEYE_START, self._on_start)

    def start(self) -> None:
        pass

    def stop(self) -> None:
        self.abort.set()
        if self.worker is not None:
            self.worker.join(timeout=10)

    # ---- inputs ------------------------------------------------------------------------------------------

    def _on_start(self, msg: HandEyeStart, _topic: str) -> None:
        self._launch(msg.views, from_fsm=False)

    def on_command(self, cmd: ModeCommand) -> None:
        if cmd.command is Command.calibrate:
            self._launch(self.settings.plan.views, from_fsm=True)
        elif cmd.command in (Command.stop, Command.home):
            self.abort.set()

    def on_fsm_lost(self) -> None:
        if self.from_fsm:  # one started from the keyboard (handeye_start) does not depend on the FSM
            self.abort_reason = "the FSM went offline, which started this calibration"
            self.abort.set()

    def _launch(self, views: int, from_fsm: bool) -> None:
        if self.worker is not None and self.worker.is_alive():
            self._publish(HandEyeResult(ok=False, reason="a calibration is already running"))
            return
        self.abort.clear()
        self.abort_reason = "stopped by the user"
        self.from_fsm = from_fsm
        self.worker = threading.Thread(target=self._run, args=(views,), daemon=True, name="handeye")
        self.worker.start()

    # ---- the procedure -----------------------------------------------------------------------------------

    def _publish(self, result: HandEyeResult) -> None:
        self.bus.publish(topics.HANDEYE_RESULT, result)

    def _progress(self, text: str) -> None:
        log.info("hand-eye: %s", text)
        self._publish(HandEyeResult(ok=False, progress=text))

    def _run(self, views: int) -> None:
        try:
            result = self._calibrate(views)
            event = ServiceEvent.calibration_finished
        except (Failed, Aborted, CameraUnavailable) as exc:
            result = HandEyeResult(ok=False, reason=str(exc))
            event = ServiceEvent.command_failed
            log.warning("hand-eye calibration ended: %s", exc)
        self._publish(result)
        if self.from_fsm:
            self.event(event, result.reason)

    def _robot(self) -> RobotState:
        try:
            return self.robot.wait_state(5.0)
        except TimeoutError:
            raise Failed("the robot bridge reports no connected robot") from None

    def _move(self, X_base_tcp: np.ndarray) -> bool:
        """Move and wait; False when the robot could not reach the pose (the stop is reset)."""
        p = self.settings.plan
        move = self.robot.send(MoveTo(pose=to_pose(X_base_tcp), speed_mps=p.speed_mps,
                                      acceleration_mps2=p.acceleration_mps2))
        deadline = time.monotonic() + p.move_timeout_s
        while not move.done():
            if self.abort.wait(0.05):
                self.robot.send(StopMotion())  # the robot does not finish a move nobody wants any more
                raise Aborted(self.abort_reason)
            if time.monotonic() > deadline:
                raise Failed(f"the robot did not finish a move within {p.move_timeout_s:g} s")
        outcome = move.result()
        if outcome.outcome is RobotOutcome.done:
            time.sleep(p.settle_s)
            return True
        log.warning("view skipped: %s", outcome.detail)
        if self._robot().safety is SafetyState.protective_stop or outcome.outcome is RobotOutcome.failed:
            self.robot.send(ResetStop())
            time.sleep(1.0)
        if outcome.outcome is RobotOutcome.stopped:
            raise Aborted(f"the robot was stopped: {outcome.detail}")
        return False

    def _look(self):
        gray, K, dist = self.camera.capture()
        state = self._robot()
        X_camera_board, corners, rms = self.board.X_camera_board(gray, K, dist)
        return to_matrix(state.tcp_pose), X_camera_board, self.marker.X_camera_target(gray, K, dist), corners, rms

    def _calibrate(self, count: int) -> HandEyeResult:
        p = self.settings.plan
        if self._robot().safety is not SafetyState.normal:
            raise Failed("the robot is stopped: release the stop first")
        X_tcp_camera_nominal = to_matrix(self.settings.camera.nominal_X_tcp_camera)
        if p.board_hint is not None:
            hint = np.asarray(p.board_hint, float)
            X_base_camera = planning.look_at(hint + [0.0, 0.0, np.mean(p.distance_m)], hint, 0.0)
            if not self._move(X_base_camera @ np.linalg.inv(X_tcp_camera_nominal)):
                raise Failed("the pose above the board hint cannot be reached")
        X_base_tcp, X_camera_board, X_camera_target, _, _ = self._look()
        if X_camera_board is None:
            raise Failed("the board is not in view of the robot camera: move the robot above it and try again")
        cols, rows = self.settings.board.squares
        center_board = np.array([cols * self.settings.board.square_m / 2, rows * self.settings.board.square_m / 2,
                                 0.0, 1.0])
        aim = (X_base_tcp @ X_tcp_camera_nominal @ X_camera_board @ center_board)[:3]
        if X_camera_target is not None:  # keep the target in view too, for base-to-target
            aim = (aim + (X_base_tcp @ X_tcp_camera_nominal @ X_camera_target)[:3, 3]) / 2
        tcp_poses, boards, target_tcp, targets = [], [], [], []
        for i, X_base_camera in enumerate(planning.views(aim, count, p.distance_m, p.tilt_deg, p.roll_deg)):
            self._progress(f"view {i + 1}/{count}")
            if not self._move(X_base_camera @ np.linalg.inv(X_tcp_camera_nominal)):
                continue
            X_base_tcp, X_camera_board, X_camera_target, corners, rms = self._look()
            if X_camera_board is not None:
                tcp_poses.append(X_base_tcp)
                boards.append(X_camera_board)
            if X_camera_target is not None:
                target_tcp.append(X_base_tcp)
                targets.append(X_camera_target)
        if len(boards) < 5:
            raise Failed(f"only {len(boards)} views saw the board (5 needed): move the robot closer to it")
        cal = calibration.calibrate(tcp_poses, boards)
        X_base_target, spread = None, 0.0
        if len(targets) >= self.settings.target.min_views:
            X_base_target, spread = calibration.base_target(target_tcp, targets, cal.chosen.X_tcp_camera)
        result = HandEyeResult(
            ok=True, views_used=len(cal.views_used), views_rejected=len(cal.views_rejected),
            methods=[HandEyeMethod(method=r.method, X_tcp_camera=to_pose(r.X_tcp_camera), residual_mm=r.residual_mm,
                                   residual_deg=r.residual_deg, agrees=r.agrees) for r in cal.methods],
            chosen=cal.chosen.method, X_tcp_camera=to_pose(cal.chosen.X_tcp_camera),
            X_base_target=to_pose(X_base_target) if X_base_target is not None else None,
            base_target_spread_mm=spread, saved_to=str(self.settings.output_path),
            reason="" if X_base_target is not None else
            f"the target marker was seen in {len(targets)} views ({self.settings.target.min_views} needed): "
            "base-to-target not computed")
        self._save(result, len(targets))
        return result

    def _save(self, result: HandEyeResult, target_views: int) -> None:
        """Write to a temporary file and rename: a crash leaves the old calibration, never half a new one."""
        def frame(pose):
            return None if pose is None else {"xyz": list(pose[:3]), "rvec": list(pose[3:])}
        doc = {
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
            "cell": self.settings.cell,
            "method": result.chosen,
            "X_tcp_camera": frame(result.X_tcp_camera),
            "X_base_target": frame(result.X_base_target),
            "base_target_spread_mm": round(result.base_target_spread_mm, 4),
            "target_views": target_views,
            "views_used": result.views_used,
            "views_rejected": result.views_rejected,
            "board": self.settings.board.model_dump(mode="json"),
            "target": self.settings.target.model_dump(mode="json"),
            "methods": [m.model_dump(mode="json") for m in result.methods],
        }
        path = self.settings.output_path
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        with open(tmp, "w") as f:
            yaml.safe_dump(doc, f, sort_keys=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        log.info("hand-eye calibration saved to %s (%s)", path, result.chosen)
