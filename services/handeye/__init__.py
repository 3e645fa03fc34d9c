"""Hand-eye calibration of the robot-mounted camera and the base-to-target transform (the design's eq. 6:
base → TCP → camera → target), driven over the bus: robot moves through the bridge, stills from the camera."""
