# The simulated UR10 (services/sim_robot). ur_rtde hard-codes the ports, so each simulator takes its own
# loopback address: 127.0.0.2, 127.0.0.3, ... (NOCODE_HOST).
host: 127.0.0.2
rate_hz: 125          # a CB3 controller runs its loop at 125 Hz
# It stands in for the controller box, which has a computer of its own: its loop runs before everything else
# here, the cameras' -10 included. At 0, beside the teaching camera and the GUI on two busy cores, its clock
# fell 2 s behind the wall clock and the bridge refused what it then took as stale. Needs CAP_SYS_NICE.
nice: -15
workspace_min: [-1.25, -1.25, -0.02]
workspace_max: [1.25, 1.25, 1.40]
