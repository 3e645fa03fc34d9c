"""python -m services.sim_robot: a simulated UR10 controller (RTDE, dashboard, script port) and its camera."""

import sys

from services.sim_robot.config import SimRobotSettings
from services.sim_robot.handlers import SimRobotService
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(SimRobotSettings, lambda settings, bus: SimRobotService(settings, bus)))
