# The suite without Docker, supervised by honcho (make run). Add each new service here and in docker-compose.yml.
broker: python -m shared.broker run
fsm: python -m services.fsm
vision: python -m services.vision
vision_teleop: python -m services.vision_teleop
voice: python -m services.voice
