"""What the bridge needs from a robot. The UR backend implements it with ur_rtde; another vendor's robot is
another implementation, and tests/test_robot_bridge.py's contract suite runs against each."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from shared.messages import Pose6, SafetyState


class BackendUnavailable(ConnectionError):
    """The robot cannot be reached or the connection broke; the message says which and how."""


class BackendRefused(RuntimeError):
    """The robot refused a command (e.g. it is protectively stopped)."""


@dataclass(frozen=True)
class BackendState:
    connected: bool
    safety: SafetyState
    program_running: bool
    q: Pose6
    tcp_pose: Pose6
    tcp_speed: Pose6
    speed_fraction: float


class RobotBackend(Protocol):
    name: str

    def connect(self) -> None:
        """Connect, or raise BackendUnavailable within the configured timeout."""

    def close(self) -> None: ...

    def state(self) -> BackendState: ...

    def move_path(self, waypoints: list[tuple[Pose6, float]], speed: float, acceleration: float,
                  process: bool) -> None:
        """Start a linear (or process-speed) path asynchronously; progress() reports it."""

    def move_to(self, pose: Pose6, speed: float, acceleration: float) -> None: ...

    def progress(self) -> int | None:
        """Index of the waypoint the running move heads for; None when no move runs."""

    def servo(self, pose: Pose6, period_s: float, lookahead_s: float, gain: float) -> None: ...

    def jog(self, twist: Pose6, acceleration: float) -> None: ...

    def stop(self, deceleration: float) -> None:
        """Stop whatever motion runs (path, servo or jog), braking at `deceleration`."""

    def set_speed_fraction(self, fraction: float) -> None: ...

    def set_tcp(self, X_flange_tcp: Pose6) -> None: ...

    def protective_stop(self) -> None:
        """Stop now and stay stopped until reset_stop()."""

    def reset_stop(self) -> str: ...
