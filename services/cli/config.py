from pydantic import Field

from shared.config import ServiceSettings


class CliSettings(ServiceSettings):
    service = "cli"

    reply_timeout_s: float = Field(5.0, gt=0, description="How long to wait for the FSM's answer.")
