"""The vision service: the index fingertip in the marker (target) frame, from a RealSense camera or a recording."""
