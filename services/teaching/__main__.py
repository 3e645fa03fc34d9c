"""python -m services.teaching: points and splines from the fingertip, saved as versioned programs."""

import sys

from services.teaching.config import TeachingSettings
from services.teaching.handlers import TeachingService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(TeachingSettings, lambda settings, bus: TeachingService(settings, bus)))
