"""python -m services.handeye: hand-eye calibration of the robot camera, and base-to-target."""

import sys

from services.handeye.config import HandEyeSettings
from services.handeye.handlers import HandEyeService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(HandEyeSettings, lambda settings, bus: HandEyeService(settings, bus)))
