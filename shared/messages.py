"""Pydantic models of every MQTT payload: the single source of truth of the wire format.

Every message carries a Header. The bus fills it in when it publishes, so code builds messages without one.
docs/asyncapi.yaml is generated from these models (python -m shared.asyncapi).
"""

from __future__ import annotations

import time
from enum import StrEnum
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, field_validator

from shared.commands import Command, Mode, ServiceEvent

SCHEMA_VERSION = 1
"""Major version of the payload schema. A receiver refuses any other major version."""

ServiceName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")]
SlotValue = float | int | str
Slots = dict[Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")], SlotValue]


class Header(BaseModel):
    model_config = ConfigDict(extra="forbid")

    schema_version: int = Field(SCHEMA_VERSION, description="Major schema version of the payload.")
    source: str = Field("", description="Service that published the message.")
    seq: int = Field(0, ge=0, description="Per-publisher sequence number, increasing by one per message.")
    stamp: float = Field(0.0, ge=0, description="Publication time, UNIX seconds.")

    @field_validator("schema_version")
    @classmethod
    def _known_version(cls, v: int) -> int:
        if v != SCHEMA_VERSION:
            raise ValueError(f"schema_version {v} is not supported (this service speaks {SCHEMA_VERSION})")
        return v


class Message(BaseModel):
    """Base of every payload: strict (unknown fields are refused) and headed."""

    model_config = ConfigDict(extra="forbid")

    header: Header = Field(default_factory=Header)


# ---- every service ---------------------------------------------------------------------------------


class Availability(StrEnum):
    online = "online"
    offline = "offline"


class ServiceStatus(Message):
    """Retained; the broker publishes `offline` as the last will when a service dies."""

    service: ServiceName
    availability: Availability
    detail: str = ""


class Heartbeat(Message):
    service: ServiceName
    uptime_s: float = Field(ge=0)
    handled: int = Field(0, ge=0, description="Messages handled since start.")
    errors: int = Field(0, ge=0, description="Messages refused or failed since start.")


class ErrorReport(Message):
    """Published by a service on its own error topic when it refuses a message it received."""

    service: ServiceName
    topic: str = Field(description="Topic of the refused message.")
    reason: str
    payload_excerpt: str = Field("", max_length=256)
    stamp: float = Field(default_factory=time.time)


# ---- intents and the main state machine ------------------------------------------------------------


class IntentSource(StrEnum):
    voice = "voice"
    gui = "gui"
    keyboard = "keyboard"


class Intent(Message):
    """A user's command, from whichever input heard it."""

    command: Command
    slots: Slots = Field(default_factory=dict, description="e.g. {'value': 50, 'unit': 'percent'}")
    source: IntentSource
    confidence: float = Field(1.0, ge=0.0, le=1.0)
    text: str = Field("", max_length=500, description="What was heard or typed, for the GUI.")


class FsmState(Message):
    """Retained: where the main controller is and what it accepts now."""

    mode: Mode
    sub_state: str = Field(description="The active mode's sub-state; equals the mode name in idle.")
    allowed_commands: list[Command]
    last_command: Command | None = None
    since: float = Field(description="When this state was entered, UNIX seconds.")


class CommandHelp(BaseModel):
    model_config = ConfigDict(extra="forbid")

    command: Command
    phrases: list[str]
    description: str


class Outcome(StrEnum):
    accepted = "accepted"
    rejected = "rejected"
    help = "help"


class IntentResult(Message):
    """The FSM's answer to every intent: accepted, rejected with a reason, or the help list."""

    intent: Intent
    outcome: Outcome
    reason: str = ""
    mode: Mode
    sub_state: str
    help: list[CommandHelp] = Field(default_factory=list)


class ModeCommand(Message):
    """An accepted command forwarded by the FSM to the service of the mode it belongs to."""

    mode: Mode
    command: Command
    slots: Slots = Field(default_factory=dict)
    sub_state: str = Field(description="The mode's sub-state after the FSM's transition.")
    intent_source: IntentSource
    intent_seq: int = Field(ge=0, description="Header seq of the intent, to correlate replies.")


class ModeEvent(Message):
    """A mode service reports something that changes the FSM's sub-state (e.g. tracking lost)."""

    mode: Mode
    event: ServiceEvent
    detail: str = ""
