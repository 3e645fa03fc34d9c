asyncapi: 3.0.0
info:
  title: nocode-hrc bus
  version: 1.0.0
  description: MQTT topics and payloads of nocode-hrc. Generated from shared/topics.py and shared/messages.py by
    `python -m shared.asyncapi`; do not edit by hand.
defaultContentType: application/json
servers:
  local:
    host: 127.0.0.1:18830
    protocol: mqtt
    protocolVersion: '5'
    security: &id001
    - $ref: '#/components/securitySchemes/accounts'
    description: 'The services'' listener (in Docker: port 1883).'
  local-tls:
    host: 127.0.0.1:18832
    protocol: secure-mqtt
    protocolVersion: '5'
    security: *id001
    description: 'MQTT over TLS, for clients on other machines (in Docker: port 8883, the one published); verify
      the broker with build/broker/secrets/tls/ca.crt.'
  local-websockets:
    host: 127.0.0.1:18831
    protocol: ws
    security: *id001
    description: The same broker over WebSockets (MQTT 5).
channels:
  status:
    address: nocode/v1/{cell}/{service}/status
    description: Retained online/offline of a service; `offline` is its last will.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
    messages:
      ServiceStatus:
        $ref: '#/components/messages/ServiceStatus'
  heartbeat:
    address: nocode/v1/{cell}/{service}/heartbeat
    description: Periodic liveness and counters of a service.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
    messages:
      Heartbeat:
        $ref: '#/components/messages/Heartbeat'
  error:
    address: nocode/v1/{cell}/{service}/error
    description: A message the service refused (invalid JSON, schema, size) and why.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
    messages:
      ErrorReport:
        $ref: '#/components/messages/ErrorReport'
  intent:
    address: nocode/v1/{cell}/{service}/intent
    description: A user's command from voice, the GUI or the keyboard.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - voice
        - gui
        - cli
    messages:
      Intent:
        $ref: '#/components/messages/Intent'
  state:
    address: nocode/v1/{cell}/{service}/state
    description: Retained current mode, sub-state and the commands allowed in it.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - fsm
    messages:
      FsmState:
        $ref: '#/components/messages/FsmState'
  result:
    address: nocode/v1/{cell}/{service}/result
    description: 'The FSM''s answer to each intent: accepted, rejected with a reason, or help.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - fsm
    messages:
      IntentResult:
        $ref: '#/components/messages/IntentResult'
  mode_command:
    address: nocode/v1/{cell}/{service}/mode_command
    description: An accepted command forwarded to the active mode's service.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - fsm
    messages:
      ModeCommand:
        $ref: '#/components/messages/ModeCommand'
  event:
    address: nocode/v1/{cell}/{service}/event
    description: A mode service's report that changes the FSM's sub-state.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - teaching
        - teleop
        - playback
        - handeye
    messages:
      ModeEvent:
        $ref: '#/components/messages/ModeEvent'
  fingertip:
    address: nocode/v1/{cell}/{service}/fingertip
    description: The index fingertip in the marker frame at camera rate.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision
    messages:
      FingertipPose:
        $ref: '#/components/messages/FingertipPose'
  marker:
    address: nocode/v1/{cell}/{service}/marker
    description: Retained target frame (marker pose) in use.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision
    messages:
      MarkerStatus:
        $ref: '#/components/messages/MarkerStatus'
  camera:
    address: nocode/v1/{cell}/{service}/camera
    description: Retained state of the camera behind a vision service.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision
        - vision_teleop
    messages:
      CameraStatus:
        $ref: '#/components/messages/CameraStatus'
  preview:
    address: nocode/v1/{cell}/{service}/preview
    description: Annotated camera view at a reduced rate, for the GUI.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision
        - vision_teleop
    messages:
      PreviewImage:
        $ref: '#/components/messages/PreviewImage'
  hand:
    address: nocode/v1/{cell}/{service}/hand
    description: The palm centre in the teleoperation camera's frame.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision_teleop
    messages:
      HandPosition:
        $ref: '#/components/messages/HandPosition'
  calibration:
    address: nocode/v1/{cell}/{service}/calibration
    description: Result of a per-user finger calibration.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - vision
    messages:
      CalibrationResult:
        $ref: '#/components/messages/CalibrationResult'
  utterance:
    address: nocode/v1/{cell}/{service}/utterance
    description: 'Every utterance heard: transcript, intent or rejection, confidence, latency.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - voice
    messages:
      Utterance:
        $ref: '#/components/messages/Utterance'
  talk:
    address: nocode/v1/{cell}/{service}/talk
    description: Push-to-talk button state, when the voice service is set to push-to-talk.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - gui
        - cli
    messages:
      TalkButton:
        $ref: '#/components/messages/TalkButton'
  teleop_status:
    address: nocode/v1/{cell}/{service}/teleop_status
    description: 'Retained: locked hand, dead-zone box, offset, motion, axes, gain, whether it drives.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - teleop
    messages:
      TeleopStatus:
        $ref: '#/components/messages/TeleopStatus'
  robot_state:
    address: nocode/v1/{cell}/{service}/robot_state
    description: The robot's joints, TCP pose, safety and program state at a steady rate.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - robot_bridge
    messages:
      RobotState:
        $ref: '#/components/messages/RobotState'
  robot_connection:
    address: nocode/v1/{cell}/{service}/robot_connection
    description: 'Retained: online, offline (stopped cleanly) or broken (lost; reconnecting), with why.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - robot_bridge
    messages:
      RobotConnection:
        $ref: '#/components/messages/RobotConnection'
  robot_command:
    address: nocode/v1/{cell}/{service}/robot_command
    description: A motion or setting for the robot bridge (path, pose, servo, jog, stop, speed, TCP).
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - teleop
        - playback
        - handeye
        - cli
    messages:
      RobotCommand:
        $ref: '#/components/messages/RobotCommand'
  robot_result:
    address: nocode/v1/{cell}/{service}/robot_result
    description: 'What became of a robot command: accepted, progress, done, refused, failed, stopped.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - robot_bridge
    messages:
      RobotResult:
        $ref: '#/components/messages/RobotResult'
  estop:
    address: nocode/v1/{cell}/{service}/estop
    description: 'Emergency stop: the bridge stops the robot at once and refuses motion until a reset. Not momentary
      on purpose: a late or retained stop is still obeyed (stopping is always safe), and the bridge keeps the latch
      on disk across its restarts.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
    messages:
      EmergencyStop:
        $ref: '#/components/messages/EmergencyStop'
  capture:
    address: nocode/v1/{cell}/{service}/capture
    description: Ask the robot-mounted camera for a still.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - handeye
    messages:
      CaptureRequest:
        $ref: '#/components/messages/CaptureRequest'
  robot_camera:
    address: nocode/v1/{cell}/{service}/robot_camera
    description: A lossless still of the robot-mounted camera, answering a capture request.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - sim_robot
    messages:
      CameraFrame:
        $ref: '#/components/messages/CameraFrame'
  sim_status:
    address: nocode/v1/{cell}/{service}/sim_status
    description: 'Retained, every second: the simulated controller''s cycles, late cycles and stalls.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - sim_robot
    messages:
      SimulatorStatus:
        $ref: '#/components/messages/SimulatorStatus'
  handeye_start:
    address: nocode/v1/{cell}/{service}/handeye_start
    description: Start a hand-eye calibration directly (the FSM's robot_calibration mode is the other way).
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - cli
    messages:
      HandEyeStart:
        $ref: '#/components/messages/HandEyeStart'
  handeye_result:
    address: nocode/v1/{cell}/{service}/handeye_result
    description: 'Retained: progress and result of the latest hand-eye calibration.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - handeye
    messages:
      HandEyeResult:
        $ref: '#/components/messages/HandEyeResult'
  teaching_progress:
    address: nocode/v1/{cell}/{service}/teaching_progress
    description: 'Retained: the program being taught, its points and splines, the latest answer.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - teaching
    messages:
      TeachingProgress:
        $ref: '#/components/messages/TeachingProgress'
  playback_progress:
    address: nocode/v1/{cell}/{service}/playback_progress
    description: 'Retained: the loaded program, parameters, dry-run path and playing progress.'
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - playback
    messages:
      PlaybackProgress:
        $ref: '#/components/messages/PlaybackProgress'
  playback_parameters:
    address: nocode/v1/{cell}/{service}/playback_parameters
    description: Playback parameters in SI units from the GUI or keyboard.
    parameters:
      cell:
        description: Work cell id.
      service:
        description: 'Publishing service (its broker account: <cell>.<service>).'
        enum:
        - gui
        - cli
    messages:
      PlaybackParametersSet:
        $ref: '#/components/messages/PlaybackParametersSet'
operations:
  publish_status:
    action: send
    channel:
      $ref: '#/channels/status'
    messages:
    - $ref: '#/channels/status/messages/ServiceStatus'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_heartbeat:
    action: send
    channel:
      $ref: '#/channels/heartbeat'
    messages:
    - $ref: '#/channels/heartbeat/messages/Heartbeat'
    bindings:
      mqtt:
        qos: 0
        retain: false
  publish_error:
    action: send
    channel:
      $ref: '#/channels/error'
    messages:
    - $ref: '#/channels/error/messages/ErrorReport'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_intent:
    action: send
    channel:
      $ref: '#/channels/intent'
    messages:
    - $ref: '#/channels/intent/messages/Intent'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_state:
    action: send
    channel:
      $ref: '#/channels/state'
    messages:
    - $ref: '#/channels/state/messages/FsmState'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_result:
    action: send
    channel:
      $ref: '#/channels/result'
    messages:
    - $ref: '#/channels/result/messages/IntentResult'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_mode_command:
    action: send
    channel:
      $ref: '#/channels/mode_command'
    messages:
    - $ref: '#/channels/mode_command/messages/ModeCommand'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_event:
    action: send
    channel:
      $ref: '#/channels/event'
    messages:
    - $ref: '#/channels/event/messages/ModeEvent'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_fingertip:
    action: send
    channel:
      $ref: '#/channels/fingertip'
    messages:
    - $ref: '#/channels/fingertip/messages/FingertipPose'
    bindings:
      mqtt:
        qos: 0
        retain: false
  publish_marker:
    action: send
    channel:
      $ref: '#/channels/marker'
    messages:
    - $ref: '#/channels/marker/messages/MarkerStatus'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_camera:
    action: send
    channel:
      $ref: '#/channels/camera'
    messages:
    - $ref: '#/channels/camera/messages/CameraStatus'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_preview:
    action: send
    channel:
      $ref: '#/channels/preview'
    messages:
    - $ref: '#/channels/preview/messages/PreviewImage'
    bindings:
      mqtt:
        qos: 0
        retain: false
  publish_hand:
    action: send
    channel:
      $ref: '#/channels/hand'
    messages:
    - $ref: '#/channels/hand/messages/HandPosition'
    bindings:
      mqtt:
        qos: 0
        retain: false
  publish_calibration:
    action: send
    channel:
      $ref: '#/channels/calibration'
    messages:
    - $ref: '#/channels/calibration/messages/CalibrationResult'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_utterance:
    action: send
    channel:
      $ref: '#/channels/utterance'
    messages:
    - $ref: '#/channels/utterance/messages/Utterance'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_talk:
    action: send
    channel:
      $ref: '#/channels/talk'
    messages:
    - $ref: '#/channels/talk/messages/TalkButton'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_teleop_status:
    action: send
    channel:
      $ref: '#/channels/teleop_status'
    messages:
    - $ref: '#/channels/teleop_status/messages/TeleopStatus'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_robot_state:
    action: send
    channel:
      $ref: '#/channels/robot_state'
    messages:
    - $ref: '#/channels/robot_state/messages/RobotState'
    bindings:
      mqtt:
        qos: 0
        retain: false
  publish_robot_connection:
    action: send
    channel:
      $ref: '#/channels/robot_connection'
    messages:
    - $ref: '#/channels/robot_connection/messages/RobotConnection'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_robot_command:
    action: send
    channel:
      $ref: '#/channels/robot_command'
    messages:
    - $ref: '#/channels/robot_command/messages/RobotCommand'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_robot_result:
    action: send
    channel:
      $ref: '#/channels/robot_result'
    messages:
    - $ref: '#/channels/robot_result/messages/RobotResult'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_estop:
    action: send
    channel:
      $ref: '#/channels/estop'
    messages:
    - $ref: '#/channels/estop/messages/EmergencyStop'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_capture:
    action: send
    channel:
      $ref: '#/channels/capture'
    messages:
    - $ref: '#/channels/capture/messages/CaptureRequest'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_robot_camera:
    action: send
    channel:
      $ref: '#/channels/robot_camera'
    messages:
    - $ref: '#/channels/robot_camera/messages/CameraFrame'
    bindings:
      mqtt:
        qos: 1
        retain: false
  publish_sim_status:
    action: send
    channel:
      $ref: '#/channels/sim_status'
    messages:
    - $ref: '#/channels/sim_status/messages/SimulatorStatus'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_handeye_start:
    action: send
    channel:
      $ref: '#/channels/handeye_start'
    messages:
    - $ref: '#/channels/handeye_start/messages/HandEyeStart'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
  publish_handeye_result:
    action: send
    channel:
      $ref: '#/channels/handeye_result'
    messages:
    - $ref: '#/channels/handeye_result/messages/HandEyeResult'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_teaching_progress:
    action: send
    channel:
      $ref: '#/channels/teaching_progress'
    messages:
    - $ref: '#/channels/teaching_progress/messages/TeachingProgress'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_playback_progress:
    action: send
    channel:
      $ref: '#/channels/playback_progress'
    messages:
    - $ref: '#/channels/playback_progress/messages/PlaybackProgress'
    bindings:
      mqtt:
        qos: 1
        retain: true
  publish_playback_parameters:
    action: send
    channel:
      $ref: '#/channels/playback_parameters'
    messages:
    - $ref: '#/channels/playback_parameters/messages/PlaybackParametersSet'
    bindings:
      mqtt:
        qos: 1
        retain: false
        messageExpiryInterval: 2
components:
  messages:
    ServiceStatus:
      name: ServiceStatus
      title: ServiceStatus
      contentType: application/json
      payload:
        $ref: '#/components/schemas/ServiceStatus'
    Heartbeat:
      name: Heartbeat
      title: Heartbeat
      contentType: application/json
      payload:
        $ref: '#/components/schemas/Heartbeat'
    ErrorReport:
      name: ErrorReport
      title: ErrorReport
      contentType: application/json
      payload:
        $ref: '#/components/schemas/ErrorReport'
    Intent:
      name: Intent
      title: Intent
      contentType: application/json
      payload:
        $ref: '#/components/schemas/Intent'
    FsmState:
      name: FsmState
      title: FsmState
      contentType: application/json
      payload:
        $ref: '#/components/schemas/FsmState'
    IntentResult:
      name: IntentResult
      title: IntentResult
      contentType: application/json
      payload:
        $ref: '#/components/schemas/IntentResult'
    ModeCommand:
      name: ModeCommand
      title: ModeCommand
      contentType: application/json
      payload:
        $ref: '#/components/schemas/ModeCommand'
    ModeEvent:
      name: ModeEvent
      title: ModeEvent
      contentType: application/json
      payload:
        $ref: '#/components/schemas/ModeEvent'
    FingertipPose:
      name: FingertipPose
      title: FingertipPose
      contentType: application/json
      payload:
        $ref: '#/components/schemas/FingertipPose'
    MarkerStatus:
      name: MarkerStatus
      title: MarkerStatus
      contentType: application/json
      payload:
        $ref: '#/components/schemas/MarkerStatus'
    CameraStatus:
      name: CameraStatus
      title: CameraStatus
      contentType: application/json
      payload:
        $ref: '#/components/schemas/CameraStatus'
    PreviewImage:
      name: PreviewImage
      title: PreviewImage
      contentType: application/json
      payload:
        $ref: '#/components/schemas/PreviewImage'
    HandPosition:
      name: HandPosition
      title: HandPosition
      contentType: application/json
      payload:
        $ref: '#/components/schemas/HandPosition'
    CalibrationResult:
      name: CalibrationResult
      title: CalibrationResult
      contentType: application/json
      payload:
        $ref: '#/components/schemas/CalibrationResult'
    Utterance:
      name: Utterance
      title: Utterance
      contentType: application/json
      payload:
        $ref: '#/components/schemas/Utterance'
    TalkButton:
      name: TalkButton
      title: TalkButton
      contentType: application/json
      payload:
        $ref: '#/components/schemas/TalkButton'
    TeleopStatus:
      name: TeleopStatus
      title: TeleopStatus
      contentType: application/json
      payload:
        $ref: '#/components/schemas/TeleopStatus'
    RobotState:
      name: RobotState
      title: RobotState
      contentType: application/json
      payload:
        $ref: '#/components/schemas/RobotState'
    RobotConnection:
      name: RobotConnection
      title: RobotConnection
      contentType: application/json
      payload:
        $ref: '#/components/schemas/RobotConnection'
    RobotCommand:
      name: RobotCommand
      title: RobotCommand
      contentType: application/json
      payload:
        $ref: '#/components/schemas/RobotCommand'
    RobotResult:
      name: RobotResult
      title: RobotResult
      contentType: application/json
      payload:
        $ref: '#/components/schemas/RobotResult'
    EmergencyStop:
      name: EmergencyStop
      title: EmergencyStop
      contentType: application/json
      payload:
        $ref: '#/components/schemas/EmergencyStop'
    CaptureRequest:
      name: CaptureRequest
      title: CaptureRequest
      contentType: application/json
      payload:
        $ref: '#/components/schemas/CaptureRequest'
    CameraFrame:
      name: CameraFrame
      title: CameraFrame
      contentType: application/json
      payload:
        $ref: '#/components/schemas/CameraFrame'
    SimulatorStatus:
      name: SimulatorStatus
      title: SimulatorStatus
      contentType: application/json
      payload:
        $ref: '#/components/schemas/SimulatorStatus'
    HandEyeStart:
      name: HandEyeStart
      title: HandEyeStart
      contentType: application/json
      payload:
        $ref: '#/components/schemas/HandEyeStart'
    HandEyeResult:
      name: HandEyeResult
      title: HandEyeResult
      contentType: application/json
      payload:
        $ref: '#/components/schemas/HandEyeResult'
    TeachingProgress:
      name: TeachingProgress
      title: TeachingProgress
      contentType: application/json
      payload:
        $ref: '#/components/schemas/TeachingProgress'
    PlaybackProgress:
      name: PlaybackProgress
      title: PlaybackProgress
      contentType: application/json
      payload:
        $ref: '#/components/schemas/PlaybackProgress'
    PlaybackParametersSet:
      name: PlaybackParametersSet
      title: PlaybackParametersSet
      contentType: application/json
      payload:
        $ref: '#/components/schemas/PlaybackParametersSet'
  schemas:
    Availability:
      enum:
      - online
      - offline
      title: Availability
      type: string
    CalibrationResult:
      additionalProperties: false
      description: Outcome of a per-user finger calibration.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        user:
          title: User
          type: string
        ok:
          title: Ok
          type: boolean
        reason:
          default: ''
          title: Reason
          type: string
        offset_finger_mm:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: 'The offset across the camera''s ray to the fingertip: along the finger, across it, up.'
          title: Offset Finger Mm
        along_ray_mm:
          default: 0.0
          description: 'The offset along the camera''s ray to the fingertip (negative: toward the camera), applied
            along each point''s own ray.'
          title: Along Ray Mm
          type: number
        samples:
          default: 0
          minimum: 0
          title: Samples
          type: integer
        residual_mm:
          default: 0.0
          minimum: 0
          title: Residual Mm
          type: number
      required:
      - user
      - ok
      title: CalibrationResult
      type: object
    CameraFrame:
      additionalProperties: false
      description: A lossless still of the robot-mounted camera with its intrinsics (K row-major, no distortion).
      properties:
        header:
          $ref: '#/components/schemas/Header'
        request_id:
          title: Request Id
          type: string
        width:
          exclusiveMinimum: 0
          title: Width
          type: integer
        height:
          exclusiveMinimum: 0
          title: Height
          type: integer
        K:
          maxItems: 9
          minItems: 9
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: K
          type: array
        png_base64:
          title: Png Base64
          type: string
      required:
      - request_id
      - width
      - height
      - K
      - png_base64
      title: CameraFrame
      type: object
    CameraState:
      enum:
      - starting
      - streaming
      - stalled
      - disconnected
      - ended
      title: CameraState
      type: string
    CameraStatus:
      additionalProperties: false
      description: 'Retained: the camera behind a vision service.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        camera:
          description: Serial number, or the recording's path.
          title: Camera
          type: string
        state:
          $ref: '#/components/schemas/CameraState'
        detail:
          default: ''
          title: Detail
          type: string
        fps:
          default: 0.0
          minimum: 0
          title: Fps
          type: number
      required:
      - camera
      - state
      title: CameraStatus
      type: object
    CaptureRequest:
      additionalProperties: false
      properties:
        header:
          $ref: '#/components/schemas/Header'
        request_id:
          maxLength: 64
          minLength: 1
          title: Request Id
          type: string
      required:
      - request_id
      title: CaptureRequest
      type: object
    Command:
      enum:
      - help
      - home
      - teaching_mode
      - teleoperation_mode
      - playback_mode
      - robot_calibration_mode
      - calibrate
      - take_point
      - begin
      - end
      - delete
      - lock
      - unlock
      - switch
      - only_x
      - only_y
      - only_z
      - axes_xy
      - axes_xz
      - axes_yz
      - all_axes
      - joint
      - load
      - set_speed
      - set_acceleration
      - set_blend
      - dry_run
      - play
      - stop
      title: Command
      type: string
    CommandHelp:
      additionalProperties: false
      properties:
        command:
          $ref: '#/components/schemas/Command'
        phrases:
          items:
            type: string
          title: Phrases
          type: array
        description:
          title: Description
          type: string
      required:
      - command
      - phrases
      - description
      title: CommandHelp
      type: object
    EmergencyStop:
      additionalProperties: false
      description: Any service (or button) may publish it; the bridge stops the robot at once, whatever it is doing.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        reason:
          maxLength: 200
          title: Reason
          type: string
      required:
      - reason
      title: EmergencyStop
      type: object
    ErrorReport:
      additionalProperties: false
      description: Published by a service on its own error topic when it refuses a message it received.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        service:
          pattern: ^[a-z][a-z0-9_]{0,31}$
          title: Service
          type: string
        topic:
          description: Topic of the refused message.
          title: Topic
          type: string
        reason:
          title: Reason
          type: string
        payload_excerpt:
          default: ''
          maxLength: 256
          title: Payload Excerpt
          type: string
        stamp:
          title: Stamp
          type: number
      required:
      - service
      - topic
      - reason
      title: ErrorReport
      type: object
    FingertipPose:
      additionalProperties: false
      description: The index fingertip at camera rate (QoS 0). Positions in metres.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        camera:
          description: Camera serial number.
          title: Camera
          type: string
        frame_number:
          minimum: 0
          title: Frame Number
          type: integer
        frame_stamp:
          description: Camera timestamp of the frame, s.
          title: Frame Stamp
          type: number
        captured_at:
          description: 'UNIX time the frame arrived from the camera: the clock commands are given on (Intent.given_at).'
          minimum: 0
          title: Captured At
          type: number
        tracking:
          $ref: '#/components/schemas/TrackingState'
        in_target_frame:
          description: 'False: no valid marker pose, p_target is absent.'
          title: In Target Frame
          type: boolean
        p_target:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Fingertip in the marker (target) frame, finger offset applied.
          title: P Target
        rvec_target:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Finger direction (landmark 7 → 8) as the Rodrigues vector of the rotation taking the target
            z axis onto it.
          title: Rvec Target
        p_camera:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Fingertip in the camera frame, before the finger offset.
          title: P Camera
        confidence:
          maximum: 1
          minimum: 0
          title: Confidence
          type: number
        latency_s:
          description: Frame arrival to publication.
          minimum: 0
          title: Latency S
          type: number
        user:
          description: Finger calibration profile in use.
          title: User
          type: string
      required:
      - camera
      - frame_number
      - frame_stamp
      - captured_at
      - tracking
      - in_target_frame
      - confidence
      - latency_s
      - user
      title: FingertipPose
      type: object
    FsmState:
      additionalProperties: false
      description: 'Retained: where the main controller is and what it accepts now.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        mode:
          $ref: '#/components/schemas/Mode'
        sub_state:
          description: The active mode's sub-state; equals the mode name in idle.
          title: Sub State
          type: string
        allowed_commands:
          items:
            $ref: '#/components/schemas/Command'
          title: Allowed Commands
          type: array
        last_command:
          anyOf:
          - $ref: '#/components/schemas/Command'
          - type: 'null'
          default: null
        since:
          description: When this state was entered, UNIX seconds.
          title: Since
          type: number
        note:
          default: ''
          description: Why the FSM last moved on its own (a service's report, a wait that timed out), for the user.
          maxLength: 500
          title: Note
          type: string
      required:
      - mode
      - sub_state
      - allowed_commands
      - since
      title: FsmState
      type: object
    HandEyeMethod:
      additionalProperties: false
      properties:
        method:
          title: Method
          type: string
        X_tcp_camera:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: X Tcp Camera
          type: array
        residual_mm:
          description: RMS spread of the board pose in the base frame over views.
          minimum: 0
          title: Residual Mm
          type: number
        residual_deg:
          minimum: 0
          title: Residual Deg
          type: number
        agrees:
          description: Within tolerance of the methods' consensus.
          title: Agrees
          type: boolean
      required:
      - method
      - X_tcp_camera
      - residual_mm
      - residual_deg
      - agrees
      title: HandEyeMethod
      type: object
    HandEyeResult:
      additionalProperties: false
      properties:
        header:
          $ref: '#/components/schemas/Header'
        ok:
          title: Ok
          type: boolean
        reason:
          default: ''
          title: Reason
          type: string
        views_used:
          default: 0
          minimum: 0
          title: Views Used
          type: integer
        views_rejected:
          default: 0
          minimum: 0
          title: Views Rejected
          type: integer
        methods:
          items:
            $ref: '#/components/schemas/HandEyeMethod'
          title: Methods
          type: array
        chosen:
          default: ''
          title: Chosen
          type: string
        X_tcp_camera:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          title: X Tcp Camera
        X_base_target:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          title: X Base Target
        base_target_spread_mm:
          default: 0.0
          minimum: 0
          title: Base Target Spread Mm
          type: number
        saved_to:
          default: ''
          title: Saved To
          type: string
        progress:
          default: ''
          title: Progress
          type: string
      required:
      - ok
      title: HandEyeResult
      type: object
    HandEyeStart:
      additionalProperties: false
      description: Start a hand-eye calibration; `views` rotation-rich poses around the board.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        views:
          default: 15
          maximum: 60
          minimum: 5
          title: Views
          type: integer
      title: HandEyeStart
      type: object
    HandPosition:
      additionalProperties: false
      description: 'Teleoperation camera: the palm centre in that camera''s frame (QoS 0).'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        camera:
          title: Camera
          type: string
        frame_number:
          minimum: 0
          title: Frame Number
          type: integer
        frame_stamp:
          default: 0.0
          description: Camera timestamp of the frame, s (the camera's own clock).
          title: Frame Stamp
          type: number
        tracking:
          $ref: '#/components/schemas/TrackingState'
        p_camera:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Palm centre in the teleoperation camera's frame, m.
          title: P Camera
        latency_s:
          description: 'Frame arrival to publication: the frame arrived at header.stamp − latency_s.'
          minimum: 0
          title: Latency S
          type: number
      required:
      - camera
      - frame_number
      - tracking
      - latency_s
      title: HandPosition
      type: object
    Header:
      additionalProperties: false
      properties:
        schema_version:
          default: 1
          description: Major schema version of the payload.
          title: Schema Version
          type: integer
        source:
          default: ''
          description: Service that published the message.
          title: Source
          type: string
        seq:
          default: 0
          description: Per-publisher sequence number, increasing by one per message.
          minimum: 0
          title: Seq
          type: integer
        stamp:
          default: 0.0
          description: Publication time, UNIX seconds.
          minimum: 0
          title: Stamp
          type: number
      title: Header
      type: object
    Heartbeat:
      additionalProperties: false
      properties:
        header:
          $ref: '#/components/schemas/Header'
        service:
          pattern: ^[a-z][a-z0-9_]{0,31}$
          title: Service
          type: string
        uptime_s:
          minimum: 0
          title: Uptime S
          type: number
        handled:
          default: 0
          description: Messages handled since start.
          minimum: 0
          title: Handled
          type: integer
        errors:
          default: 0
          description: Messages refused or failed since start.
          minimum: 0
          title: Errors
          type: integer
      required:
      - service
      - uptime_s
      title: Heartbeat
      type: object
    Intent:
      additionalProperties: false
      description: A user's command, from whichever input heard it.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        command:
          $ref: '#/components/schemas/Command'
        slots:
          description: 'e.g. {''value'': 50, ''unit'': ''percent''}'
          patternProperties:
            ^[a-z][a-z0-9_]{0,31}$:
              anyOf:
              - type: number
              - type: integer
              - type: string
          title: Slots
          type: object
        source:
          $ref: '#/components/schemas/IntentSource'
        confidence:
          default: 1.0
          maximum: 1.0
          minimum: 0.0
          title: Confidence
          type: number
        text:
          default: ''
          description: What was heard or typed, for the GUI.
          maxLength: 500
          title: Text
          type: string
        given_at:
          anyOf:
          - minimum: 0
            type: number
          - type: 'null'
          default: null
          description: 'UNIX time the person gave the command: when the speech started, or the key press or click.
            Teaching cuts splines and takes points at this time, not when the intent arrives. None: the header''s
            stamp.'
          title: Given At
        given_until:
          anyOf:
          - minimum: 0
            type: number
          - type: 'null'
          default: null
          description: 'UNIX time the speech ended (None: given_at).'
          title: Given Until
      required:
      - command
      - source
      title: Intent
      type: object
    IntentResult:
      additionalProperties: false
      description: 'The FSM''s answer to every intent: accepted, rejected with a reason, or the help list.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        intent:
          $ref: '#/components/schemas/Intent'
        outcome:
          $ref: '#/components/schemas/Outcome'
        reason:
          default: ''
          title: Reason
          type: string
        mode:
          $ref: '#/components/schemas/Mode'
        sub_state:
          title: Sub State
          type: string
        help:
          items:
            $ref: '#/components/schemas/CommandHelp'
          title: Help
          type: array
      required:
      - intent
      - outcome
      - mode
      - sub_state
      title: IntentResult
      type: object
    IntentSource:
      enum:
      - voice
      - gui
      - keyboard
      title: IntentSource
      type: string
    Jog:
      additionalProperties: false
      description: A TCP twist in the base frame; repeated while jogging (the watchdog stops a quiet stream).
      properties:
        kind:
          const: jog
          default: jog
          title: Kind
          type: string
        twist:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: Twist
          type: array
        acceleration_mps2:
          default: 0.5
          exclusiveMinimum: 0
          maximum: 5.0
          title: Acceleration Mps2
          type: number
      required:
      - twist
      title: Jog
      type: object
    JogJoint:
      additionalProperties: false
      description: Joint speeds (rad/s, base to wrist 3); repeated while jogging, like Jog.
      properties:
        kind:
          const: jog_joint
          default: jog_joint
          title: Kind
          type: string
        speeds:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: Speeds
          type: array
        acceleration_rads2:
          default: 1.0
          exclusiveMinimum: 0
          maximum: 10.0
          title: Acceleration Rads2
          type: number
      required:
      - speeds
      title: JogJoint
      type: object
    MarkerStatus:
      additionalProperties: false
      description: 'Retained: the target frame the vision service uses.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        camera:
          title: Camera
          type: string
        detected:
          description: Marker seen in the latest frame.
          title: Detected
          type: boolean
        valid:
          description: A target frame is in force (possibly held after the marker was hidden).
          title: Valid
          type: boolean
        X_camera_target:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: The target frame in the camera frame.
          title: X Camera Target
        reprojection_px:
          default: 0.0
          minimum: 0
          title: Reprojection Px
          type: number
        views_averaged:
          default: 0
          minimum: 0
          title: Views Averaged
          type: integer
      required:
      - camera
      - detected
      - valid
      title: MarkerStatus
      type: object
    Mode:
      enum:
      - idle
      - teaching
      - teleoperation
      - playback
      - robot_calibration
      title: Mode
      type: string
    ModeCommand:
      additionalProperties: false
      description: An accepted command forwarded by the FSM to the service of the mode it belongs to.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        mode:
          $ref: '#/components/schemas/Mode'
        command:
          $ref: '#/components/schemas/Command'
        slots:
          patternProperties:
            ^[a-z][a-z0-9_]{0,31}$:
              anyOf:
              - type: number
              - type: integer
              - type: string
          title: Slots
          type: object
        sub_state:
          description: The mode's sub-state after the FSM's transition.
          title: Sub State
          type: string
        intent_source:
          $ref: '#/components/schemas/IntentSource'
        intent_seq:
          description: Header seq of the intent, to correlate replies.
          minimum: 0
          title: Intent Seq
          type: integer
        given_at:
          description: UNIX time the person gave the command (the intent's given_at).
          minimum: 0
          title: Given At
          type: number
      required:
      - mode
      - command
      - sub_state
      - intent_source
      - intent_seq
      - given_at
      title: ModeCommand
      type: object
    ModeEvent:
      additionalProperties: false
      description: A mode service reports something that changes the FSM's sub-state (e.g. tracking lost).
      properties:
        header:
          $ref: '#/components/schemas/Header'
        mode:
          $ref: '#/components/schemas/Mode'
        event:
          $ref: '#/components/schemas/ServiceEvent'
        detail:
          default: ''
          title: Detail
          type: string
      required:
      - mode
      - event
      title: ModeEvent
      type: object
    MovePath:
      additionalProperties: false
      description: Linear moves through waypoints (movel, or process-speed movep), blended where a radius is given.
      properties:
        kind:
          const: move_path
          default: move_path
          title: Kind
          type: string
        waypoints:
          items:
            $ref: '#/components/schemas/Waypoint'
          maxItems: 2000
          minItems: 1
          title: Waypoints
          type: array
        speed_mps:
          exclusiveMinimum: 0
          maximum: 3.0
          title: Speed Mps
          type: number
        acceleration_mps2:
          exclusiveMinimum: 0
          maximum: 15.0
          title: Acceleration Mps2
          type: number
        process:
          default: false
          description: 'movep: constant tool speed through the blends.'
          title: Process
          type: boolean
      required:
      - waypoints
      - speed_mps
      - acceleration_mps2
      title: MovePath
      type: object
    MoveTo:
      additionalProperties: false
      properties:
        kind:
          const: move_to
          default: move_to
          title: Kind
          type: string
        pose:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: Pose
          type: array
        speed_mps:
          exclusiveMinimum: 0
          maximum: 3.0
          title: Speed Mps
          type: number
        acceleration_mps2:
          exclusiveMinimum: 0
          maximum: 15.0
          title: Acceleration Mps2
          type: number
      required:
      - pose
      - speed_mps
      - acceleration_mps2
      title: MoveTo
      type: object
    ObjectView:
      additionalProperties: false
      description: A taught object as the GUI shows it (target frame, m).
      properties:
        kind:
          enum:
          - point
          - spline
          title: Kind
          type: string
        points:
          description: The point, or the spline's robot waypoints.
          items:
            maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          title: Points
          type: array
        raw_points:
          default: 0
          description: Frames recorded (splines).
          minimum: 0
          title: Raw Points
          type: integer
      required:
      - kind
      - points
      title: ObjectView
      type: object
    Outcome:
      enum:
      - accepted
      - rejected
      - help
      title: Outcome
      type: string
    PlaybackParametersSet:
      additionalProperties: false
      description: 'From the GUI (when it is too noisy to speak): parameters in SI units, refused when out of range.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        speed_mps:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          title: Speed Mps
        acceleration_mps2:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          title: Acceleration Mps2
        blend_m:
          anyOf:
          - minimum: 0
            type: number
          - type: 'null'
          default: null
          title: Blend M
        motion:
          anyOf:
          - enum:
            - linear
            - process
            type: string
          - type: 'null'
          default: null
          title: Motion
      title: PlaybackParametersSet
      type: object
    PlaybackProgress:
      additionalProperties: false
      description: 'Retained: the loaded program, its parameters, and how far the robot is.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        program:
          default: ''
          title: Program
          type: string
        version:
          default: 0
          minimum: 0
          title: Version
          type: integer
        sub_state:
          title: Sub State
          type: string
        speed_mps:
          default: 0.0
          minimum: 0
          title: Speed Mps
          type: number
        acceleration_mps2:
          default: 0.0
          minimum: 0
          title: Acceleration Mps2
          type: number
        blend_m:
          default: 0.0
          minimum: 0
          title: Blend M
          type: number
        motion:
          default: linear
          title: Motion
          type: string
        waypoints:
          default: 0
          minimum: 0
          title: Waypoints
          type: integer
        waypoint:
          anyOf:
          - type: integer
          - type: 'null'
          default: null
          title: Waypoint
        path_base:
          description: 'Dry run: the TCP path in the base frame.'
          items:
            maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          title: Path Base
          type: array
        code_dir:
          default: ''
          description: Where the robot code (URScript, KRL, RAPID, JSON, CSV) was written.
          title: Code Dir
          type: string
        programs:
          description: 'The saved programs'' names: a spoken ''load <name>'' is taken only for one of them.'
          items:
            type: string
          title: Programs
          type: array
        command:
          anyOf:
          - $ref: '#/components/schemas/Command'
          - type: 'null'
          default: null
        ok:
          default: true
          title: Ok
          type: boolean
        feedback:
          default: ''
          title: Feedback
          type: string
      required:
      - sub_state
      title: PlaybackProgress
      type: object
    PreviewImage:
      additionalProperties: false
      description: 'Reduced-rate annotated view for the GUI (QoS 0): landmarks, marker axes, the path so far.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        frame_number:
          minimum: 0
          title: Frame Number
          type: integer
        captured_at:
          description: UNIX time the frame arrived from the camera.
          minimum: 0
          title: Captured At
          type: number
        width:
          exclusiveMinimum: 0
          title: Width
          type: integer
        height:
          exclusiveMinimum: 0
          title: Height
          type: integer
        jpeg_base64:
          title: Jpeg Base64
          type: string
      required:
      - frame_number
      - captured_at
      - width
      - height
      - jpeg_base64
      title: PreviewImage
      type: object
    ResetStop:
      additionalProperties: false
      description: Release a protective stop (after the cause is gone) and restart the control program.
      properties:
        kind:
          const: reset_stop
          default: reset_stop
          title: Kind
          type: string
      title: ResetStop
      type: object
    RobotCommand:
      additionalProperties: false
      description: A command for the robot bridge, the only door to a robot.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        command_id:
          description: Every target of a stream carries the stream's id.
          maxLength: 64
          minLength: 1
          title: Command Id
          type: string
        action:
          discriminator: kind
          oneOf:
          - $ref: '#/components/schemas/MovePath'
          - $ref: '#/components/schemas/MoveTo'
          - $ref: '#/components/schemas/ServoTo'
          - $ref: '#/components/schemas/Jog'
          - $ref: '#/components/schemas/JogJoint'
          - $ref: '#/components/schemas/StopMotion'
          - $ref: '#/components/schemas/SetSpeedFraction'
          - $ref: '#/components/schemas/SetTcp'
          - $ref: '#/components/schemas/ResetStop'
          title: Action
        origin_stamp:
          anyOf:
          - minimum: 0
            type: number
          - type: 'null'
          default: null
          description: UNIX time of the observation this command answers (a camera frame's arrival), for latency.
          title: Origin Stamp
      required:
      - command_id
      - action
      title: RobotCommand
      type: object
    RobotConnection:
      additionalProperties: false
      description: 'Retained: whether the bridge reaches its robot, and why not.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        backend:
          title: Backend
          type: string
        link:
          $ref: '#/components/schemas/RobotLink'
        detail:
          default: ''
          title: Detail
          type: string
      required:
      - backend
      - link
      title: RobotConnection
      type: object
    RobotLink:
      description: The bridge's connection to the robot controller (as VDA 5050 says it).
      enum:
      - online
      - offline
      - broken
      title: RobotLink
      type: string
    RobotOutcome:
      enum:
      - accepted
      - progress
      - done
      - refused
      - failed
      - stopped
      title: RobotOutcome
      type: string
    RobotResult:
      additionalProperties: false
      properties:
        header:
          $ref: '#/components/schemas/Header'
        command_id:
          title: Command Id
          type: string
        kind:
          title: Kind
          type: string
        outcome:
          $ref: '#/components/schemas/RobotOutcome'
        detail:
          default: ''
          title: Detail
          type: string
        waypoint:
          anyOf:
          - minimum: 0
            type: integer
          - type: 'null'
          default: null
          description: Index of the waypoint the path heads for.
          title: Waypoint
      required:
      - command_id
      - kind
      - outcome
      title: RobotResult
      type: object
    RobotState:
      additionalProperties: false
      description: The robot as the bridge sees it, at a steady rate (QoS 0).
      properties:
        header:
          $ref: '#/components/schemas/Header'
        backend:
          title: Backend
          type: string
        connected:
          title: Connected
          type: boolean
        safety:
          $ref: '#/components/schemas/SafetyState'
          default: normal
        program_running:
          default: false
          title: Program Running
          type: boolean
        moving:
          default: false
          title: Moving
          type: boolean
        q:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Joint angles, rad.
          title: Q
        tcp_pose:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: X_base_tcp as a pose.
          title: Tcp Pose
        tcp_speed:
          anyOf:
          - maxItems: 6
            minItems: 6
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: TCP twist in the base frame, m/s and rad/s.
          title: Tcp Speed
        speed_fraction:
          default: 1.0
          maximum: 1
          minimum: 0
          title: Speed Fraction
          type: number
        active_command:
          default: ''
          title: Active Command
          type: string
        detail:
          default: ''
          title: Detail
          type: string
      required:
      - backend
      - connected
      title: RobotState
      type: object
    SafetyState:
      enum:
      - normal
      - protective_stop
      - emergency_stop
      title: SafetyState
      type: string
    ServiceEvent:
      description: What a mode service reports back that changes the FSM's sub-state (not sayable by a user).
      enum:
      - calibration_finished
      - recording_interrupted
      - hand_lost
      - playback_finished
      - command_failed
      title: ServiceEvent
      type: string
    ServiceStatus:
      additionalProperties: false
      description: Retained; the broker publishes `offline` as the last will when a service dies.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        service:
          pattern: ^[a-z][a-z0-9_]{0,31}$
          title: Service
          type: string
        availability:
          $ref: '#/components/schemas/Availability'
        detail:
          default: ''
          title: Detail
          type: string
      required:
      - service
      - availability
      title: ServiceStatus
      type: object
    ServoTo:
      additionalProperties: false
      description: One target of a servo stream (teleoperation); the stream must keep coming or the watchdog stops
        it.
      properties:
        kind:
          const: servo
          default: servo
          title: Kind
          type: string
        pose:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: Pose
          type: array
        period_s:
          default: 0.008
          maximum: 0.2
          minimum: 0.002
          title: Period S
          type: number
        lookahead_s:
          default: 0.1
          maximum: 0.2
          minimum: 0.03
          title: Lookahead S
          type: number
        gain:
          default: 300.0
          maximum: 2000
          minimum: 100
          title: Gain
          type: number
      required:
      - pose
      title: ServoTo
      type: object
    SetSpeedFraction:
      additionalProperties: false
      properties:
        kind:
          const: speed_fraction
          default: speed_fraction
          title: Kind
          type: string
        fraction:
          maximum: 1.0
          minimum: 0.0
          title: Fraction
          type: number
      required:
      - fraction
      title: SetSpeedFraction
      type: object
    SetTcp:
      additionalProperties: false
      properties:
        kind:
          const: set_tcp
          default: set_tcp
          title: Kind
          type: string
        X_flange_tcp:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: X Flange Tcp
          type: array
      required:
      - X_flange_tcp
      title: SetTcp
      type: object
    SimulatorStatus:
      additionalProperties: false
      description: 'The simulated controller''s clock against the wall clock: cycles it computed late (to catch
        up after

        the process was held up) and time it gave up after a stall.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        rate_hz:
          exclusiveMinimum: 0
          title: Rate Hz
          type: number
        cycles:
          description: Control cycles computed since start.
          minimum: 0
          title: Cycles
          type: integer
        sim_time_s:
          description: 'Simulated time: cycles / rate, the RTDE timestamp.'
          minimum: 0
          title: Sim Time S
          type: number
        late_cycles:
          description: Cycles computed more than one cycle after their wall-clock time.
          minimum: 0
          title: Late Cycles
          type: integer
        worst_lag_s:
          description: The furthest the loop has been behind the wall clock.
          minimum: 0
          title: Worst Lag S
          type: number
        skipped_s:
          description: Wall time given up after stalls longer than the catch-up limit.
          minimum: 0
          title: Skipped S
          type: number
        rtde_clients:
          description: RTDE clients receiving data packages now.
          minimum: 0
          title: Rtde Clients
          type: integer
      required:
      - rate_hz
      - cycles
      - sim_time_s
      - late_cycles
      - worst_lag_s
      - skipped_s
      - rtde_clients
      title: SimulatorStatus
      type: object
    StopMotion:
      additionalProperties: false
      properties:
        kind:
          const: stop
          default: stop
          title: Kind
          type: string
        deceleration_mps2:
          default: 2.0
          exclusiveMinimum: 0
          maximum: 15.0
          title: Deceleration Mps2
          type: number
      title: StopMotion
      type: object
    TalkButton:
      additionalProperties: false
      description: 'Push-to-talk from the GUI or the keyboard: the voice service listens while pressed.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        pressed:
          title: Pressed
          type: boolean
      required:
      - pressed
      title: TalkButton
      type: object
    TeachingProgress:
      additionalProperties: false
      description: 'Retained: the program being taught, its objects, and the answer to the latest command.'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        program:
          title: Program
          type: string
        version:
          default: 0
          minimum: 0
          title: Version
          type: integer
        sub_state:
          title: Sub State
          type: string
        objects:
          items:
            $ref: '#/components/schemas/ObjectView'
          title: Objects
          type: array
        command:
          anyOf:
          - $ref: '#/components/schemas/Command'
          - type: 'null'
          default: null
        ok:
          default: true
          title: Ok
          type: boolean
        feedback:
          default: ''
          title: Feedback
          type: string
      required:
      - program
      - sub_state
      title: TeachingProgress
      type: object
    TeleopMotion:
      enum:
      - translation
      - rotation
      - joint
      title: TeleopMotion
      type: string
    TeleopStatus:
      additionalProperties: false
      description: 'Retained: what the teleoperation does with the hand now (the GUI draws the box and the offset).'
      properties:
        header:
          $ref: '#/components/schemas/Header'
        locked:
          title: Locked
          type: boolean
        driving:
          description: Commands are streaming to the robot.
          title: Driving
          type: boolean
        law:
          enum:
          - position
          - rate
          title: Law
          type: string
        motion:
          $ref: '#/components/schemas/TeleopMotion'
        axes:
          description: Base-frame axes the hand moves, e.g. 'xy'.
          pattern: ^x?y?z?$
          title: Axes
          type: string
        joint:
          anyOf:
          - maximum: 6
            minimum: 1
            type: integer
          - type: 'null'
          default: null
          description: 'Joint mode: the joint the hand turns.'
          title: Joint
        gain:
          exclusiveMinimum: 0
          title: Gain
          type: number
        p_lock_camera:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: Where the hand was locked, teleop camera frame, m.
          title: P Lock Camera
        box_half_m:
          description: Half edge of the dead-zone box around the locked hand.
          minimum: 0
          title: Box Half M
          type: number
        offset_camera:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: The hand from where it was locked, camera frame, m.
          title: Offset Camera
        offset_base:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default: null
          description: That offset mapped to the base frame, m.
          title: Offset Base
        detail:
          default: ''
          title: Detail
          type: string
      required:
      - locked
      - driving
      - law
      - motion
      - axes
      - gain
      - box_half_m
      title: TeleopStatus
      type: object
    TrackingState:
      enum:
      - tracked
      - predicted
      - lost
      title: TrackingState
      type: string
    Utterance:
      additionalProperties: false
      description: Every utterance the voice service heard, for the GUI's 'commands heard'.
      properties:
        header:
          $ref: '#/components/schemas/Header'
        text:
          description: The transcript.
          maxLength: 500
          title: Text
          type: string
        outcome:
          $ref: '#/components/schemas/UtteranceOutcome'
        command:
          anyOf:
          - $ref: '#/components/schemas/Command'
          - type: 'null'
          default: null
        slots:
          patternProperties:
            ^[a-z][a-z0-9_]{0,31}$:
              anyOf:
              - type: number
              - type: integer
              - type: string
          title: Slots
          type: object
        confidence:
          maximum: 1
          minimum: 0
          title: Confidence
          type: number
        reason:
          default: ''
          title: Reason
          type: string
        engine:
          title: Engine
          type: string
        latency_s:
          description: End of speech to publication.
          minimum: 0
          title: Latency S
          type: number
      required:
      - text
      - outcome
      - confidence
      - engine
      - latency_s
      title: Utterance
      type: object
    UtteranceOutcome:
      enum:
      - intent
      - rejected
      - confirm
      - cancelled
      title: UtteranceOutcome
      type: string
    Waypoint:
      additionalProperties: false
      properties:
        pose:
          maxItems: 6
          minItems: 6
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          - type: number
          title: Pose
          type: array
        blend_m:
          default: 0.0
          description: Blend radius at this waypoint (0 = stop here).
          maximum: 0.5
          minimum: 0
          title: Blend M
          type: number
      required:
      - pose
      title: Waypoint
      type: object
  securitySchemes:
    accounts:
      type: userPassword
      description: One broker account per cell and service, <cell>.<service> (passwords generated by `make broker-setup`;
        a cell's tools have cli, cli.2 ... cli.8); the account is the connection's client id. The broker's ACL lets
        an account read only nocode/v1/<cell>/# and write only the kinds its service publishes, below nocode/v1/<cell>/<service>/.
        No anonymous access.
