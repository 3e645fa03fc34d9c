"""A simulated UR10 (CB3) that speaks the real controller's protocols: RTDE on 30004, the dashboard on
29999 and the script port 30003, so the real ur_rtde client drives it as it drives the real robot."""
