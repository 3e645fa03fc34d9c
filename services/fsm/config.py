from pydantic import Field

from shared.config import ServiceSettings


class FsmSettings(ServiceSettings):
    service = "fsm"

    min_confidence: float = Field(0.5, ge=0.0, le=1.0,
                                  description="Intents heard with less confidence are refused: 'please repeat'.")
