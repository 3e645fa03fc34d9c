"""The robot bridge: the only door from the suite to a robot. MQTT robot commands → a robot backend (ur_rtde
for Universal Robots), robot state back at a steady rate, and the safety checks that hold for every backend."""
