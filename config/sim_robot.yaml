# The simulated UR10 (services/sim_robot). ur_rtde hard-codes the ports, so each simulator takes its own
# loopback address: 127.0.0.2, 127.0.0.3, ... (NOCODE_HOST).
host: 127.0.0.2
rate_hz: 125          # a CB3 controller runs its loop at 125 Hz
workspace_min: [-1.25, -1.25, -0.02]
workspace_max: [1.25, 1.25, 1.40]
