"""python -m services.vision_teleop: the teleoperation camera's palm centre."""

import sys

from services.vision_teleop.config import VisionTeleopSettings
from services.vision_teleop.handlers import VisionTeleopService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(VisionTeleopSettings, lambda settings, bus: VisionTeleopService(settings, bus)))
