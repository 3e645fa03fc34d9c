# Teleoperation (services/teleop). Fields and their units: services/teleop/config.py. SI units: m, rad, s.
law: position            # position: the hand places the TCP; rate: a joystick (the hand beyond a box drives the speed)
mapping:
  # p_base = R_base_teleopcam @ p_teleopcam (rows). Default: the camera beside the robot looks at the user, who
  # stands in front of the robot facing it; see the README's table.
  R_base_teleopcam: [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
position:
  gain: 1.0              # robot metres per hand metre
  rotation_gain_rad_per_m: 6.0
  dead_zone_m: 0.002
rate:
  box_half_m: 0.02       # the dead-zone box around the locked hand
  speed_per_m: 2.0       # m/s per metre beyond the box
  angular_per_m: 8.0
  jog_acceleration_mps2: 1.0
joint:
  drive_teleopcam: [-1, 0, 0]   # the hand toward the user's right turns the joint positively
  rad_per_s_per_m: 5.0
  max_speed_rads: 0.5
limits:
  max_speed_mps: 0.15
  max_angular_speed_rads: 0.6
  max_lead_m: 0.015       # the servo target never more than this ahead of the TCP (the bridge refuses 20 mm)
  robot_state_max_age_s: 0.5  # an older robot state: the servo target is held until a newer one comes
filter:                  # One Euro filter, and one-frame jumps of the palm (mis-detections)
  min_cutoff_hz: 1.0
  beta: 20.0
  jump_m: 0.06
  jump_frames: 3
stream_hz: 125           # servo targets per second (a CB3 runs at 125 Hz)
hold_s: 0.1              # rate law and joints: an older palm position drives no speed
stall_s: 1.0             # no palm position for this long: unlocked, lock again (the robot stood still long before)
