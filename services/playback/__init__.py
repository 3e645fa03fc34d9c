"""The playback mode: a taught program converted to the robot base frame, written as robot code
(URScript, KUKA KRL, ABB RAPID, JSON, CSV) and played through the robot bridge."""
