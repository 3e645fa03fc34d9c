# The robot bridge (services/robot_bridge): the only door to a robot.
backend: ur_rtde
# The robot's link (commands judged and sent, the servo stream, its watchdog) runs beside the cameras (their
# -10), not after them: at 0, on CI's busy machine, it took a command 2.4 s after it was sent and refused it
# as stale (bus.command_max_age_s). Needs CAP_SYS_NICE.
nice: -10
ur:
  host: 127.0.0.2        # the simulated UR10 of make demo; a real robot's address on the cell network
  connect_timeout_s: 3
safety:
  workspace_min: [-1.2, -1.2, 0.0]
  workspace_max: [1.2, 1.2, 1.3]
  max_tcp_speed_mps: 0.5
  max_acceleration_mps2: 3.0
  max_servo_step_m: 0.02
  watchdog_s: 0.25
state_rate_hz: 25
