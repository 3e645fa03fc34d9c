"""The playback mode (its sub-state is the FSM's: ready / playing): load a program, take parameters
by voice (percent of the configured maxima, blend in mm) or from the GUI (SI units), convert to the base
frame, write the robot code, dry-run or play through the robot bridge, stop at once."""

from __future__ import annotations

import logging
import os
from datetime import UTC, datetime
from pathlib import Path

from services.playback.config import PlaybackSettings
from shared import topics
from shared.bus import Bus
from shared.commands import IDLE_SUB_STATE, Command, Mode, PlaybackState, ServiceEvent
from shared.messages import (
    ModeCommand,
    MovePath,
    MoveTo,
    PlaybackParametersSet,
    PlaybackProgress,
    RobotOutcome,
    RobotResult,
    StopMotion,
    Waypoint,
)
from shared.mode_service import ModeService
from shared.program import PlaybackParameters, Program
from shared.program_store import ProgramError, open_for_service
from shared.robot_client import RobotClient, RobotFuture
from shared.robot_code import codegen
from shared.robot_code.conversion import ConversionError, RobotWaypoint, load_X_base_target, to_base

log = logging.getLogger(__name__)


class PlaybackService(ModeService):
    mode = Mode.playback

    def __init__(self, settings: PlaybackSettings, bus: Bus):
        super().__init__(bus)  # its lock is re-entrant: a robot answer may complete a future in the sender
        self.answer: tuple[Command | None, bool, str] = (None, True, "")  # the latest answer shown
        self.settings = settings
        self.store = open_for_service(settings.database)
        self.program: Program | None = None
        self.version = 0
        self.params = PlaybackParameters()
        self.waypoints: list[RobotWaypoint] = []
        self.robot = RobotClient(bus)
        self.motion: RobotFuture | None = None  # the move under way (transfer, then the path)
        self.waypoint: int | None = None
        self.code_dir = ""
        self.path_base: list = []
        bus.subscribe(topics.PLAYBACK_PARAMETERS, self._on_parameters)

    def start(self) -> None:
        self._publish(None, True, "")

    def stop(self) -> None:
        with self.lock:
            if self.motion is not None:
                self.robot.send(StopMotion(deceleration_mps2=3.0))

    # ---- outputs ----------------------------------------------------------------------------------------------

    def on_sub_state(self) -> None:
        self._publish(*self.answer, log_it=False)  # the same answer, in the sub-state the FSM moved to

    def _publish(self, command: Command | None, ok: bool, feedback: str, log_it: bool = True) -> None:
        self.answer = (command, ok, feedback)
        if feedback and log_it:
            (log.info if ok else log.warning)("%s: %s", command.value if command else "-", feedback)
        p = self.params
        self.bus.publish(topics.PLAYBACK_PROGRESS, PlaybackProgress(
            program=self.program.name if self.program else "", version=self.version,
            sub_state=self.sub_state.value if self.sub_state else IDLE_SUB_STATE,
            speed_mps=p.speed_mps, acceleration_mps2=p.acceleration_mps2, blend_m=p.blend_m, motion=p.motion,
            waypoints=len(self.waypoints), waypoint=self.waypoint, path_base=self.path_base, code_dir=self.code_dir,
            programs=self._saved(), command=command, ok=ok, feedback=feedback))

    def _saved(self) -> list[str]:
        try:
            return self.store.names()
        except ProgramError as exc:
            log.warning("cannot list the saved programs: %s", exc)
            return []

    # ---- inputs -------------------------------------------------------------------------------------------------

    def on_command(self, cmd: ModeCommand) -> None:
        c = cmd.command
        if c in (Command.playback_mode, Command.load):
            self._load(str(cmd.slots.get("name", "")) if c is Command.load else "")
        elif c in (Command.set_speed, Command.set_acceleration, Command.set_blend):
            self._set_from_voice(c, cmd.slots)
        elif c is Command.dry_run:
            self._dry_run()
        elif c is Command.play:
            self._play()
        elif c in (Command.stop, Command.home):
            self._stop(c)

    def _on_parameters(self, msg: PlaybackParametersSet, _topic: str) -> None:
        with self.lock:
            lim, errors = self.settings.limits, []
            if msg.speed_mps is not None and msg.speed_mps > lim.max_speed_mps:
                errors.append(f"speed {msg.speed_mps:g} m/s (allowed up to {lim.max_speed_mps:g})")
            if msg.acceleration_mps2 is not None and msg.acceleration_mps2 > lim.max_acceleration_mps2:
                errors.append(f"acceleration {msg.acceleration_mps2:g} m/s² (allowed up to "
                              f"{lim.max_acceleration_mps2:g})")
            if msg.blend_m is not None and msg.blend_m > lim.max_blend_m:
                errors.append(f"blend {msg.blend_m * 1000:g} mm (allowed up to {lim.max_blend_m * 1000:g})")
            if errors:
                self._publish(None, False, "refused: " + "; ".join(errors))
                return
            update = {k: v for k, v in msg.model_dump(exclude={"header"}).items() if v is not None}
            self._apply(self.params.model_copy(update=update), None)

    def _on_progress(self, result: RobotResult) -> None:
        with self.lock:
            self.waypoint = result.waypoint
            self._publish(Command.play, True, f"waypoint {result.waypoint} of {len(self.waypoints)}")

    def _on_transferred(self, move: RobotFuture) -> None:
        with self.lock:
            if move is not self.motion:
                return  # stopped or superseded meanwhile
            if move.result().outcome is RobotOutcome.done:
                self._send_path()
            else:
                self._finished(move)

    def _finished(self, move: RobotFuture) -> None:
        with self.lock:
            if move is not self.motion:
                return
            result = move.result()
            self.motion, self.waypoint = None, None
            was_playing = self.sub_state is PlaybackState.playing
            if result.outcome is RobotOutcome.done:
                self._publish(Command.play, True, f"{self.program.name} played")
                if was_playing:
                    self.event(ServiceEvent.playback_finished, self.program.name)
            elif result.outcome is RobotOutcome.stopped:
                self._publish(Command.stop, True, f"stopped: {result.detail}")
            else:
                self._publish(Command.play, False, f"the robot did not play it: {result.detail}")
                if was_playing:
                    self.event(ServiceEvent.command_failed, result.detail)

    # ---- commands -----------------------------------------------------------------------------------------------

    def _load(self, name: str) -> None:
        try:
            name = name or self.store.latest() or ""
            if not name:
                self.program = None
                self._publish(Command.load, False, "no programs saved yet: teach one first")
                return
            self.program = self.store.load(name)
            self.version = self.store.versions(name)[-1][0]
        except ProgramError as exc:
            self._publish(Command.load, False, str(exc))
            return
        self.params, self.waypoints, self.path_base, self.code_dir = self.program.parameters, [], [], ""
        self._publish(Command.load, True, f"loaded {name} (version {self.version}, "
                                          f"{len(self.program.objects)} objects)")

    def _set_from_voice(self, command: Command, slots: dict) -> None:
        """Scale a slot the FSM checked against the vocabulary's range: percent of the maxima, blend in mm."""
        value, lim = slots["value"], self.settings.limits
        if command is Command.set_blend:
            self._apply(self.params.model_copy(update={"blend_m": value / 1000}), command)
            return
        field, maximum = (("speed_mps", lim.max_speed_mps) if command is Command.set_speed
                          else ("acceleration_mps2", lim.max_acceleration_mps2))
        self._apply(self.params.model_copy(update={field: maximum * value / 100}), command)

    def _apply(self, params: PlaybackParameters, command: Command | None) -> None:
        self.params = PlaybackParameters.model_validate(params.model_dump())
        if self.program is not None:
            self.program = self.program.model_copy(update={"parameters": self.params})
            self.version = self.store.save(self.program, note="parameters")
        self.waypoints = []
        p = self.params
        self._publish(command, True, f"speed {p.speed_mps:.3f} m/s, acceleration {p.acceleration_mps2:.2f} m/s², "
                                     f"blend {p.blend_m * 1000:g} mm")

    def _prepare(self, command: Command) -> bool:
        """Convert and write the robot code; False (and the user told why) when it cannot be done."""
        if self.program is None:
            self._load("")
            if self.program is None:
                return False
        try:
            X_base_target = load_X_base_target(self.settings.calibration)
            self.waypoints = to_base(self.program.model_copy(update={"parameters": self.params}), X_base_target,
                                     self.settings.tool)
        except ConversionError as exc:
            self._publish(command, False, str(exc))
            return False
        self.path_base = [w.pose[:3] for w in self.waypoints]
        self.code_dir = str(self._write_code())
        return True

    def _write_code(self) -> Path:
        header = codegen.CodeHeader(self.program.name, self.version,
                                    datetime.now(UTC).isoformat(timespec="seconds"))
        folder = self.settings.code_dir / header.identifier
        folder.mkdir(parents=True, exist_ok=True)
        for fmt, ext in codegen.FORMATS.items():
            text = codegen.generate(fmt, header, self.waypoints, self.params, self.settings.tool.X_flange_tcp)
            path = folder / f"{header.identifier}{ext}"
            tmp = path.with_suffix(ext + ".tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
        return folder

    def _dry_run(self) -> None:
        if self._prepare(Command.dry_run):
            self._publish(Command.dry_run, True, f"{len(self.waypoints)} waypoints; robot code in {self.code_dir}")

    def _play(self) -> None:
        if not self._prepare(Command.play):
            self.event(ServiceEvent.command_failed, "nothing to play")
            return
        self.waypoint = None
        tool = self.settings.tool
        # to the approach pose at the transfer speed first, then the program at its own speed
        self.motion = self.robot.send(MoveTo(pose=self.waypoints[0].pose, speed_mps=tool.transfer_speed_mps,
                                             acceleration_mps2=tool.transfer_acceleration_mps2))
        self.motion.add_done_callback(self._on_transferred)
        self._publish(Command.play, True, f"playing {self.program.name}: {len(self.waypoints)} waypoints")

    def _send_path(self) -> None:
        self.motion = self.robot.send(MovePath(
            speed_mps=self.params.speed_mps, acceleration_mps2=self.params.acceleration_mps2,
            process=self.params.motion == "process",
            waypoints=[Waypoint(pose=w.pose, blend_m=w.blend_m) for w in self.waypoints]), self._on_progress)
        self.motion.add_done_callback(self._finished)

    def on_fsm_lost(self) -> None:
        if self.motion is not None:
            self.robot.send(StopMotion(deceleration_mps2=3.0))
            self._publish(Command.stop, True, "stopping the robot: the main controller went offline")

    def _stop(self, command: Command) -> None:
        if self.motion is not None:
            self.robot.send(StopMotion(deceleration_mps2=3.0))
        self._publish(command, True, "stopping the robot" if self.motion else "")
