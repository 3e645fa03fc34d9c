# The teaching mode (services/teaching). Programs go to the SQLite database below, a version per change.
database: build/programs.db
name_prefix: program
take_point:
  frames: 10          # stable tracked frames averaged into one point
  stable_mm: 3.0
  timeout_s: 3.0
  max_move_mm: 20.0  # a take the finger leaves (for the next point) before it held still is refused
spline:
  outlier_mm: 4.0
  smoothing_frames: 9
  tolerance_mm: 0.5   # Ramer-Douglas-Peucker
  min_frames: 5
  max_unseen_mm: 10.0   # refused: the fingertip moved this far across frames the camera missed
