"""The teleoperation camera: the user's palm centre in that camera's frame, for the teleop service."""
