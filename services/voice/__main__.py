"""python -m services.voice: offline spoken commands to intents."""

import sys

from services.voice.config import VoiceSettings
from services.voice.handlers import VoiceService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(VoiceSettings, lambda settings, bus: VoiceService(settings, bus)))
