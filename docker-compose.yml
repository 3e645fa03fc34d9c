# nocode-hrc on the industrial PC: `make broker-setup` once (generates the accounts), then `docker compose up`.
# Profiles: (none) broker + controller; `sim` adds the simulated side (today: the scripted demo session);
# `hardware` is for the camera and robot drivers, which join as their services land.
# Every service here is also in the Procfile (the path without Docker).

x-service: &service
  build:
    context: .
    dockerfile: docker/service.Dockerfile
  image: nocode-hrc/service:latest
  depends_on: [broker]
  restart: unless-stopped
  environment:
    NOCODE_CELL: ${NOCODE_CELL:-cell1}

services:
  broker:
    image: eclipse-mosquitto:2.0
    ports:
      - "1883:1883"   # MQTT for services on other machines
      - "9001:9001"   # WebSockets for the browser GUI
    volumes:
      - ./build/broker/docker/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro
      - ./build/broker/docker/passwd:/mosquitto/config/passwd:ro
      - ./broker/acl:/mosquitto/config/acl:ro
      - broker-data:/mosquitto/data
    restart: unless-stopped

  fsm:
    <<: *service
    command: ["python", "-m", "services.fsm"]
    secrets:
      - {source: fsm, target: fsm.password}

  demo:
    <<: *service
    profiles: [sim]
    restart: "no"
    depends_on: [fsm]
    command: ["python", "-m", "services.cli.demo"]
    secrets:
      - {source: cli, target: cli.password}

volumes:
  broker-data:

secrets:
  fsm: {file: ./build/broker/secrets/fsm.password}
  cli: {file: ./build/broker/secrets/cli.password}
