"""python -m services.fsm: run the main controller."""

import sys

from services.fsm.config import FsmSettings
from services.fsm.handlers import FsmService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(FsmSettings, lambda settings, bus: FsmService(settings, bus)))
