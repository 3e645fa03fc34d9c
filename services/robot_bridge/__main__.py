"""python -m services.robot_bridge: MQTT robot commands to a robot backend (ur_rtde), state back."""

import sys

from services.robot_bridge.config import RobotBridgeSettings
from services.robot_bridge.handlers import RobotBridge
from shared.runner import run_service

if __name__ == "__main__":
    sys.exit(run_service(RobotBridgeSettings, lambda settings, bus: RobotBridge(settings, bus)))
