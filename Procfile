# The suite without Docker, supervised by honcho (make run). Add each new service here and in docker-compose.yml.
broker: python -m shared.broker run
fsm: python -m services.fsm
