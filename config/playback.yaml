# The playback mode (services/playback).
database: build/programs.db
calibration: config/robot_calibration.yaml   # written by the robot calibration (services/handeye)
code_dir: build/programs                     # URScript, KRL, RAPID, JSON, CSV of each program
limits:                  # what 100 % means for "set speed 50" and "set acceleration 50"
  max_speed_mps: 0.25
  max_acceleration_mps2: 1.2
  max_blend_m: 0.05
tool:
  orientation: normal    # normal: tool axis into the table; finger: along the taught finger direction
  approach_m: 0.05       # start and end above the path
  lift_m: 0.03           # lift between objects (not between two points)
  X_flange_tcp: [0, 0, 0, 0, 0, 0]
  transfer_speed_mps: 0.25  # from where the robot is to the approach pose
  transfer_acceleration_mps2: 1.0
