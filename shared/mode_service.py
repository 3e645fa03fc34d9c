"""What every mode service (teaching, teleoperation, playback, hand-eye) shares: the FSM's commands of its
own mode, the mode's sub-state as the FSM says it, and events back to the FSM.

The FSM is the one source of sub-state: a forwarded command carries the sub-state after its transition, and
the retained FSM state carries the sub-state after a transition an event caused. A mode service never sets
its sub-state itself; it reports an event and the FSM moves.

When the FSM goes offline (its last will), the mode is no longer active: nothing the FSM started keeps the
robot moving (teleoperation lets go of the hand, playback and an FSM-started calibration stop), and a
restarted FSM, which comes up idle, starts it again only on a new command.
"""

from __future__ import annotations

import logging
import threading
from enum import StrEnum

from shared import topics
from shared.bus import Bus
from shared.commands import IDLE_SUB_STATE, SUB_STATES, Mode, ServiceEvent
from shared.messages import Availability, FsmState, ModeCommand, ModeEvent, ServiceStatus

log = logging.getLogger(__name__)


class ModeService:
    mode: Mode

    def __init__(self, bus: Bus):
        self.bus = bus
        self.lock = threading.RLock()  # handlers, timers and robot callbacks of the service take it
        self.sub_state: StrEnum | None = None  # None: the mode is not active
        bus.subscribe(topics.MODE_COMMAND, self._on_mode_command, publisher="fsm")
        bus.subscribe(topics.FSM_STATE, self._on_fsm_state, publisher="fsm")
        bus.subscribe(topics.STATUS, self._on_fsm_status, publisher="fsm")

    @property
    def active(self) -> bool:
        return self.sub_state is not None

    def _sub_state(self, mode: Mode, name: str) -> StrEnum | None:
        if mode is not self.mode or name == IDLE_SUB_STATE:
            return None
        return SUB_STATES[self.mode](name)

    def _on_fsm_state(self, state: FsmState, _topic: str) -> None:
        with self.lock:
            sub_state = self._sub_state(state.mode, state.sub_state)
            if sub_state != self.sub_state:
                self.sub_state = sub_state
                self.on_sub_state()

    def _on_fsm_status(self, status: ServiceStatus, _topic: str) -> None:
        if status.availability is not Availability.offline:
            return
        with self.lock:
            if self.active:
                log.warning("%s: the FSM went offline (%s): leaving the mode", self.mode.value, status.detail)
                self.sub_state = None
                self.on_sub_state()
                self.on_fsm_lost()

    def _on_mode_command(self, cmd: ModeCommand, _topic: str) -> None:
        if cmd.mode is not self.mode:
            return
        with self.lock:
            self.sub_state = self._sub_state(cmd.mode, cmd.sub_state)
            self.on_command(cmd)

    def on_command(self, cmd: ModeCommand) -> None:
        """A command of this mode, the sub-state already updated; called with `self.lock` held."""
        raise NotImplementedError

    def on_sub_state(self) -> None:
        """The FSM moved the sub-state on its own (after an event): e.g. show it again; `self.lock` is held."""

    def on_fsm_lost(self) -> None:
        """The FSM died while this mode was active (after on_sub_state): stop what it started; lock held."""

    def event(self, event: ServiceEvent, detail: str = "") -> None:
        """Tell the FSM what happened; it moves the sub-state (and says so in its state)."""
        log.info("%s: %s %s", self.mode.value, event.value, detail)
        self.bus.publish(topics.MODE_EVENT, ModeEvent(mode=self.mode, event=event, detail=detail))
