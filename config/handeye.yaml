# Hand-eye calibration (services/handeye). The result goes to config/robot_calibration.yaml.
camera:
  source: sim              # sim: the simulated robot's camera; realsense: a RealSense on the tool (camera.serial)
  nominal_X_tcp_camera: [0.03, -0.06, 0.04, 0.0, 0.0, -1.57]   # rough mount, only to keep the board in view
plan:
  views: 15
  distance_m: [0.50, 0.65]
  tilt_deg: [10, 30]
  roll_deg: 40
  board_hint: [0.617, -0.427, 0.0]   # the simulated cell: between the ChArUco board and the target marker
board: {dictionary: DICT_5X5_100, squares: [7, 5], square_m: 0.04, marker_m: 0.03}
target: {dictionary: DICT_4X4_50, marker_id: 0, size_m: 0.10}
