# The teleoperation camera (services/vision_teleop), a D435 facing the user. Fields: services/vision_teleop/config.py
# Runs before other work on the computer, as the teaching camera does (config/vision.yaml says why).
nice: -10
source:
  kind: recording
  serial: ""
  path: build/recordings/teleop.db3
  real_time: true
filters:
  decimation: 2
  spatial: false
tracking:
  max_predicted_frames: 3    # losing the hand stops the robot: bridge only the shortest dropouts
  roi: [0.0, 0.0, 1.0, 1.0]  # the palm is near this camera: the whole image
  min_cutoff_hz: 4.0         # a plain low-pass (about the 3-frame average it replaces): the teleop
  beta: 0.0                  #   service filters the palm again with its own One Euro (services/teleop)
