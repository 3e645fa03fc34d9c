"""python -m services.vision: the teaching camera's fingertip in the marker frame."""

import sys

from services.vision.config import VisionSettings
from services.vision.handlers import VisionService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(VisionSettings, lambda settings, bus: VisionService(settings, bus)))
