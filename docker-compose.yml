# nocode-hrc on the industrial PC: `make broker-setup` once (generates the accounts), then `docker compose up`.
# Profiles: (none) broker + controller; `sim` adds the simulated side (cameras played from recordings, the
# scripted demo session, the simulated UR10); `hardware` the live drivers (RealSense cameras by serial, the
# UR10 at $ROBOT_IP).
# Every service here is also in the Procfile (the path without Docker).

x-service: &service
  build:
    context: .
    dockerfile: docker/service.Dockerfile
  image: nocode-hrc/service:latest

x-voice: &voice
  <<: *service
  build:
    context: .
    dockerfile: docker/service.Dockerfile
    args:
      EXTRAS: voice
      APT_PACKAGES: libportaudio2
      MODELS: "true"
  image: nocode-hrc/voice:latest

x-vision: &vision
  <<: *service
  build:
    context: .
    dockerfile: docker/service.Dockerfile
    args:
      EXTRAS: vision
      APT_PACKAGES: libusb-1.0-0 libgl1 libglib2.0-0
  image: nocode-hrc/vision:latest
  cap_add: [SYS_NICE]  # the cameras' frames before other work (nice in config/vision.yaml)
  volumes:
    - ./build/recordings:/app/build/recordings:ro
    - ./build/profiles:/app/build/profiles
  depends_on: [broker]
  restart: unless-stopped
  environment:
    NOCODE_CELL: ${NOCODE_CELL:-cell1}

x-robot: &robot
  <<: *service
  build:
    context: .
    dockerfile: docker/service.Dockerfile
    args:
      EXTRAS: robot
  image: nocode-hrc/robot:latest
  cap_add: [SYS_NICE]  # the controller's loop and the robot's link before other work (config/*.yaml nice)
  depends_on: [broker]
  restart: unless-stopped

services:
  broker:
    image: eclipse-mosquitto:2.0
    ports:
      # only TLS leaves the machine (clients verify with build/broker/secrets/tls/ca.crt and set bus.tls);
      # the services here reach 1883 on the compose network, and nothing publishes the WebSocket listener
      - "8883:8883"
    volumes:
      - ./build/broker/docker/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro
      - ./build/broker/docker/passwd:/mosquitto/config/passwd:ro
      - ./build/broker/docker/acl:/mosquitto/config/acl:ro
      - ./build/broker/secrets/tls:/mosquitto/config/tls:ro
      - broker-data:/mosquitto/data
    restart: unless-stopped

  fsm:
    <<: *service
    command: ["python", "-m", "services.fsm"]
    secrets:
      - {source: fsm, target: "${NOCODE_CELL:-cell1}.fsm.password"}

  # the teaching camera: a recording (default and `sim`) or the live D415 (`hardware`)
  vision:
    <<: *vision
    command: ["python", "-m", "services.vision"]
    profiles: [sim]
    secrets:
      - {source: vision, target: "${NOCODE_CELL:-cell1}.vision.password"}

  vision-live:
    <<: *vision
    command: ["python", "-m", "services.vision"]
    profiles: [hardware]
    privileged: true            # USB access to the RealSense
    volumes:
      - /dev/bus/usb:/dev/bus/usb
      - ./build/profiles:/app/build/profiles
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_SOURCE__KIND: live
      NOCODE_SOURCE__SERIAL: ${TEACHING_CAMERA_SERIAL:-}
    secrets:
      - {source: vision, target: "${NOCODE_CELL:-cell1}.vision.password"}

  # the teleoperation camera facing the user (a D435)
  vision_teleop:
    <<: *vision
    command: ["python", "-m", "services.vision_teleop"]
    profiles: [sim]
    secrets:
      - {source: vision_teleop, target: "${NOCODE_CELL:-cell1}.vision_teleop.password"}

  vision_teleop-live:
    <<: *vision
    command: ["python", "-m", "services.vision_teleop"]
    profiles: [hardware]
    privileged: true
    volumes:
      - /dev/bus/usb:/dev/bus/usb
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_SOURCE__KIND: live
      NOCODE_SOURCE__SERIAL: ${TELEOP_CAMERA_SERIAL:-}
    secrets:
      - {source: vision_teleop, target: "${NOCODE_CELL:-cell1}.vision_teleop.password"}

  # speech: the microphone of the industrial PC (`hardware`), or a stream of spoken commands (`sim`)
  voice-live:
    <<: *voice
    command: ["python", "-m", "services.voice"]
    profiles: [hardware]
    devices:
      - /dev/snd:/dev/snd
    secrets:
      - {source: voice, target: "${NOCODE_CELL:-cell1}.voice.password"}

  voice:
    <<: *voice
    command: ["python", "-m", "services.voice"]
    profiles: [sim]
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_AUDIO__KIND: file
      NOCODE_AUDIO__PATH: build/audio/demo
      NOCODE_AUDIO__LOOP: "true"
      NOCODE_VAD__PUSH_TO_TALK: "true"
    volumes:
      - ./build/audio:/app/build/audio:ro
    secrets:
      - {source: voice, target: "${NOCODE_CELL:-cell1}.voice.password"}

  # teaching and playback: programs in build/programs.db, robot code in build/programs/
  teaching:
    <<: *service
    build:
      context: .
      dockerfile: docker/service.Dockerfile
      args:
        EXTRAS: teaching
    image: nocode-hrc/teaching:latest
    command: ["python", "-m", "services.teaching"]
    volumes:
      - ./build:/app/build
    secrets:
      - {source: teaching, target: "${NOCODE_CELL:-cell1}.teaching.password"}

  playback:
    <<: *service
    build:
      context: .
      dockerfile: docker/service.Dockerfile
      args:
        EXTRAS: teaching
    image: nocode-hrc/teaching:latest
    command: ["python", "-m", "services.playback"]
    volumes:
      - ./build:/app/build
      - ./config:/app/config:ro
    secrets:
      - {source: playback, target: "${NOCODE_CELL:-cell1}.playback.password"}

  # teleoperation: the hand in front of the teleoperation camera drives the robot through the bridge
  teleop:
    <<: *service
    build:
      context: .
      dockerfile: docker/service.Dockerfile
      args:
        EXTRAS: teleop
    image: nocode-hrc/teleop:latest
    command: ["python", "-m", "services.teleop"]
    volumes:
      - ./config:/app/config:ro
    secrets:
      - {source: teleop, target: "${NOCODE_CELL:-cell1}.teleop.password"}

  # the operator's page: http://<industrial PC>:8080 (touch screen, a laptop beside the cell). It binds every
  # interface inside its container, so it asks for the operator password (build/broker/secrets/gui_operator.password)
  gui:
    <<: *service
    build:
      context: .
      dockerfile: docker/service.Dockerfile
      args:
        EXTRAS: gui
    image: nocode-hrc/gui:latest
    command: ["python", "-m", "services.gui"]
    ports:
      - "8080:8080"
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_HOST: 0.0.0.0
      NOCODE_OPERATOR_PASSWORD_FILE: /run/secrets/gui_operator.password
    volumes:
      - ./build:/app/build
    secrets:
      - {source: gui, target: "${NOCODE_CELL:-cell1}.gui.password"}
      - {source: gui_operator, target: gui_operator.password}

  # the simulated UR10: its RTDE, dashboard and client interface ports on the compose network (host sim_robot)
  sim_robot:
    <<: *robot
    command: ["python", "-m", "services.sim_robot"]
    profiles: [sim]
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_HOST: 0.0.0.0
    secrets:
      - {source: sim_robot, target: "${NOCODE_CELL:-cell1}.sim_robot.password"}

  # the only door to a robot: the simulator (`sim`) or the real UR10 (`hardware`, ROBOT_IP)
  robot_bridge:
    <<: *robot
    command: ["python", "-m", "services.robot_bridge"]
    profiles: [sim]
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_UR__HOST: sim_robot
    secrets:
      - {source: robot_bridge, target: "${NOCODE_CELL:-cell1}.robot_bridge.password"}

  robot_bridge-live:
    <<: *robot
    command: ["python", "-m", "services.robot_bridge"]
    profiles: [hardware]
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_UR__HOST: ${ROBOT_IP:-}
    secrets:
      - {source: robot_bridge, target: "${NOCODE_CELL:-cell1}.robot_bridge.password"}

  # hand-eye calibration; writes config/robot_calibration.yaml
  handeye:
    <<: *robot
    command: ["python", "-m", "services.handeye"]
    profiles: [sim]
    volumes:
      - ./config:/app/config
    secrets:
      - {source: handeye, target: "${NOCODE_CELL:-cell1}.handeye.password"}

  handeye-live:
    <<: *robot
    build:
      context: .
      dockerfile: docker/service.Dockerfile
      args:
        EXTRAS: robot,vision
        APT_PACKAGES: libusb-1.0-0
    image: nocode-hrc/robot-vision:latest
    command: ["python", "-m", "services.handeye"]
    profiles: [hardware]
    privileged: true            # USB access to the robot-mounted RealSense
    volumes:
      - /dev/bus/usb:/dev/bus/usb
      - ./config:/app/config
    environment:
      NOCODE_CELL: ${NOCODE_CELL:-cell1}
      NOCODE_CAMERA__SOURCE: realsense
      NOCODE_CAMERA__SERIAL: ${ROBOT_CAMERA_SERIAL:-}
      NOCODE_PLAN__BOARD_HINT: "null"
    secrets:
      - {source: handeye, target: "${NOCODE_CELL:-cell1}.handeye.password"}

  demo:
    <<: *service
    profiles: [sim]
    restart: "no"
    depends_on: [fsm]
    command: ["python", "-m", "testbed.demo"]
    secrets:
      - {source: cli, target: "${NOCODE_CELL:-cell1}.cli.password"}

volumes:
  broker-data:

secrets:
  fsm: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.fsm.password"}
  cli: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.cli.password"}
  vision: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.vision.password"}
  vision_teleop: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.vision_teleop.password"}
  voice: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.voice.password"}
  sim_robot: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.sim_robot.password"}
  robot_bridge: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.robot_bridge.password"}
  handeye: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.handeye.password"}
  teaching: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.teaching.password"}
  playback: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.playback.password"}
  teleop: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.teleop.password"}
  gui: {file: "./build/broker/secrets/${NOCODE_CELL:-cell1}.gui.password"}
  gui_operator: {file: ./build/broker/secrets/gui_operator.password}
