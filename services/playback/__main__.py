"""python -m services.playback: taught programs to robot code and motion, through the robot bridge."""

import sys

from services.playback.config import PlaybackSettings
from services.playback.handlers import PlaybackService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(PlaybackSettings, lambda settings, bus: PlaybackService(settings, bus)))
