"""The scripted demo session (make demo): drives the suite as a user would, and shows what it sees.

python -m services.cli.demo [--pace SECONDS]
"""

from __future__ import annotations

import argparse
import queue
import sys
import time

from services.cli.client import IntentClient, NoAnswer
from services.cli.config import CliSettings
from services.cli.render import result_lines, state_line
from services.cli.robot import RobotClient, handeye_lines, state_text
from shared import topics
from shared.bus import Bus, BusError
from shared.config import ConfigError, load_settings
from shared.messages import (CalibrationResult, CameraState, CameraStatus, FingertipPose, HandPosition, TalkButton,
                             Utterance)

SESSION = [
    ("A mode change mid-recording is refused, with the way out", ["begin", "playback mode", "end"]),
    ("Undo, ask for help, go home", ["delete", "help", "home"]),
    ("Teleoperation: lock the hand, switch to rotation, release", ["teleoperation mode", "lock", "switch",
                                                                   "unlock", "home"]),
    ("Playback: set parameters by voice, an out-of-range one is refused",
     ["playback mode", "set speed 50", "set blend 5", "set speed 200", "play", "stop", "home"]),
]


class Watcher:
    """The vision side of the demo: camera state, calibration results and a sample of fingertip poses."""

    def __init__(self, settings: CliSettings):
        self.bus = Bus(settings.bus, settings.cell, "cli", persistent=False)
        self.events: queue.Queue = queue.Queue()
        for channel in (topics.CAMERA, topics.CALIBRATION, topics.FINGERTIP, topics.HAND, topics.UTTERANCE):
            self.bus.subscribe(channel, lambda msg, topic: self.events.put(msg))
        self.bus.start(wait_s=15)

    def wait(self, accept, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                msg = self.events.get(timeout=max(deadline - time.monotonic(), 0.01))
            except queue.Empty:
                break
            if accept(msg):
                return msg
        return None


def fingertip_line(p: FingertipPose) -> str:
    where = ("no target frame" if p.p_target is None else
             "x {:6.1f}  y {:6.1f}  z {:5.1f} mm (marker frame)".format(*(1000 * v for v in p.p_target)))
    return f"  frame {p.frame_number:4d}  {p.tracking.value:<9} {where}"


def teaching_with_the_camera(client: IntentClient, watcher: Watcher, pace: float) -> None:
    print("\n== Teaching camera: calibrate the fingertip on the marker, then follow it", flush=True)
    streaming = watcher.wait(lambda m: isinstance(m, CameraStatus) and m.header.source == "vision"
                             and m.state is CameraState.streaming, 30)
    if streaming is None:
        print("  (no teaching camera is streaming: skipped)")
        return
    for phrase in ("teaching mode", "calibrate"):
        print(f"> {phrase}")
        print("\n".join(result_lines(client.say(phrase))))
    result = watcher.wait(lambda m: isinstance(m, CalibrationResult), 20)
    if result is None:
        print("  calibration: no result")
    elif result.ok:
        print("  calibration of {}: offset along/across/up {:.1f} / {:.1f} / {:.1f} mm over {} frames".format(
            result.user, *result.offset_finger_mm, result.samples))
    else:
        print(f"  calibration failed: {result.reason}")
    until, next_line = time.monotonic() + 12, 0.0
    while time.monotonic() < until:
        pose = watcher.wait(lambda m: isinstance(m, FingertipPose), 2)
        if pose is None:
            break
        if time.monotonic() >= next_line:
            print(fingertip_line(pose), flush=True)
            next_line = time.monotonic() + 0.7
    hand = watcher.wait(lambda m: isinstance(m, HandPosition) and m.p_camera is not None, 5)
    if hand is not None:
        print("  teleoperation camera: palm at x {:.0f} y {:.0f} z {:.0f} mm (camera frame)".format(
            *(1000 * v for v in hand.p_camera)))
    time.sleep(pace)


def speaking(client: IntentClient, watcher: Watcher, utterances: int = 5) -> None:
    """Hold the push-to-talk button while the demo's speaker says its commands."""
    print("\n== Voice: holding the talk button; the speaker says a few commands", flush=True)
    watcher.bus.publish(topics.TALK, TalkButton(pressed=True))
    heard = 0
    while heard < utterances:
        u = watcher.wait(lambda m: isinstance(m, Utterance), 20)
        if u is None:
            print("  (nothing heard: is the voice service running?)")
            break
        heard += 1
        what = f"→ {u.command.value}" if u.outcome.value == "intent" else f"✗ {u.reason}"
        print(f"  heard {u.text!r} {what} (confidence {u.confidence:.2f}, {1000 * u.latency_s:.0f} ms)")
        time.sleep(0.3)
        print("    ", state_line(client.state), flush=True)
    watcher.bus.publish(topics.TALK, TalkButton(pressed=False))


def robot_session(settings: CliSettings, client: IntentClient, pace: float) -> None:
    print("\n== Robot: the simulated UR10 (real RTDE protocol) moves a 50 mm square through the bridge", flush=True)
    with RobotClient(settings.bus, settings.cell, timeout_s=30.0) as robot:
        try:
            print(" ", state_text(robot.wait_state()))
        except TimeoutError as exc:
            print(f"  (skipped: {exc})")
            return
        result, error_mm = robot.square(0.05, 0.1, 0.005, lambda r: print(f"  heading for waypoint {r.waypoint}"))
        print(f"  path {result.outcome.value}; back at the start within {error_mm:.3f} mm", flush=True)
        print("\n== Robot calibration: hand-eye with the robot camera, then the target in the base frame", flush=True)
        for phrase in ("robot calibration", "calibrate"):
            time.sleep(pace)
            print(f"> {phrase}")
            print("\n".join(result_lines(client.say(phrase))))
        h = robot.wait_handeye(300, on_progress=lambda text: print(f"  {text}", flush=True))
        print("\n".join("  " + line for line in handeye_lines(h)), flush=True)
        time.sleep(0.5)
        print("  ", state_line(client.wait_state()))
        print("> home")
        print("\n".join(result_lines(client.say("home"))))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.cli.demo")
    parser.add_argument("--pace", type=float, default=0.8, help="seconds between commands")
    parser.add_argument("--no-camera", action="store_true", help="skip the camera part of the session")
    parser.add_argument("--no-robot", action="store_true", help="skip the robot part of the session")
    args = parser.parse_args(argv)
    try:
        settings = load_settings(CliSettings)
        watcher = None if args.no_camera else Watcher(settings)
        with IntentClient(settings.bus, settings.cell, timeout_s=15.0) as client:
            print("demo: FSM is", state_line(client.wait_state()), flush=True)
            if watcher is not None:
                teaching_with_the_camera(client, watcher, args.pace)
            else:
                print("\n".join(result_lines(client.say("teaching mode"))))
            for title, phrases in SESSION:
                print(f"\n== {title}", flush=True)
                for phrase in phrases:
                    time.sleep(args.pace)
                    print(f"> {phrase}")
                    # the vocabulary refuses "set speed 200" before it is sent, as the voice NLU will
                    try:
                        print("\n".join(result_lines(client.say(phrase))))
                    except ValueError as exc:
                        print(f"✗ {exc}")
                    print("  ", state_line(client.wait_state()), flush=True)
            if watcher is not None:
                speaking(client, watcher)
            if not args.no_robot:
                robot_session(settings, client, args.pace)
            print("\ndemo: done", flush=True)
            return 0
    except (ConfigError, BusError, NoAnswer) as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
