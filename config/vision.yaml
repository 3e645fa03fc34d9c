# The teaching camera (services/vision). Fields: services/vision/config.py
# Runs before other work on the computer: with two other processes using both cores, a frame took 33-35 ms
# (p95) at nice 0 and 4-10 % of the frames of a pointing recording were longer than a camera period; at -10
# 21 ms and none. Below 0 needs CAP_SYS_NICE (docker-compose.yml gives it).
nice: -10
source:
  kind: recording            # live: a RealSense chosen by serial; recording: a .db3/.bag file
  serial: ""                 # live: the D415 above the table ('' = the first camera found)
  path: build/recordings/demo.db3
  real_time: true
  loop: false
  exit_at_end: false         # true: once the recording has ended, the service exits (0): a headless run is done
  color_size: [848, 480]     # the D415 colour at 848x480: 69° wide, fx ~615 px
  depth_size: [848, 480]
  fps: 30
filters:
  decimation: 2              # measured: whole-frame filtering 15-25 ms at 848x480, 6-8 ms after 2x decimation
  spatial: false             # measured: smears the finger's depth toward the table by 3-5 mm (make bench-vision)
  temporal: false            # measured (make bench-e2e): smears a moving finger's depth, traced paths 5-7 mm low; off: <= 3 mm
  hole_filling: true
marker:
  dictionary: DICT_4X4_50
  marker_id: 0
  size_m: 0.10
  hold_s: 10.0               # keep the averaged marker pose this long while the marker is hidden
tracking:
  max_predicted_frames: 6    # Kalman bridges dropouts up to 0.2 s at 30 FPS
  # One Euro along the table's axes (the marker's). Across the table: a held point steady, a moving one
  # without lag (cut-off 30 Hz at 0.1 m/s). Along its normal, where the depth noise goes, harder: 10 Hz at
  # 0.1 m/s, a 1.5 mm lag lifting the finger at that speed (30 instead of 100: 0.19 mm steadier, 5 mm lag).
  # Chosen on the tuning crops in varied cells (jitter 0.60 -> 0.30 mm, circle 1.76 -> 1.24 mm RMS per frame).
  min_cutoff_hz: 0.5
  beta: 300.0
  d_cutoff_hz: 1.0
  normal: [0.3, 100.0, 0.3]  # min_cutoff_hz, beta, d_cutoff_hz
calibration:
  reference_target: [0.0, -0.05, 0.0]  # fingertip held on the middle of the marker's near edge (10 cm marker)
  duration_s: 1.0
  user: default
preview:
  rate_hz: 15  # the GUI shows at least 15 frames a second (make bench-gui)
  width: 640
