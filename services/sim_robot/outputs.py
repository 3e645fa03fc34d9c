"""What the controller reports each control cycle, made once per cycle for every client of every
interface (RTDE, primary/secondary, realtime): joint and tool state, modes, drives, I/O. Units: SI."""

from __future__ import annotations

import functools

import numpy as np

from services.sim_robot import rtde_wire as w
from services.sim_robot import ur10
from services.sim_robot.controller import (
    SAFETY_NORMAL,
    SAFETY_PROTECTIVE,
    SAFETY_ROBOT_ESTOP,
    Controller,
    RobotMode,
)
from services.sim_robot.dynamics import GRAVITY_MPS2
from shared.poses import to_pose

ARM_VOLTAGE_V = JOINT_VOLTAGE_V = 48.0
IDLE_CURRENT_A = 0.4  # the powered arm's electronics
JOINT_RUNNING, JOINT_POWER_OFF, JOINT_IDLE = 253, 239, 255


def joint_mode(ctl: Controller) -> int:
    return {RobotMode.POWER_OFF: JOINT_POWER_OFF, RobotMode.IDLE: JOINT_IDLE}.get(ctl.robot_mode, JOINT_RUNNING)


def cycle_outputs(ctl: Controller) -> dict[str, object]:
    """This cycle's output values (registers aside), made once per cycle for every client of every
    interface; call with the controller's lock held."""
    if ctl.output_cache is not None and ctl.output_cache[0] == ctl.cycles:
        return ctl.output_cache[1]
    safety = SAFETY_ROBOT_ESTOP if ctl.emergency_stop else SAFETY_PROTECTIVE if ctl.protective_stop else SAFETY_NORMAL
    safety_bits = ((1 if safety == SAFETY_NORMAL else 0) | (ctl.protective_stop << 2)
                   | ((ctl.emergency_stop << 6) | (ctl.emergency_stop << 7)))
    powered = int(ctl.robot_mode is not RobotMode.POWER_OFF)  # bit 0 of the robot status: power on
    tcp_pose, flange_pose, tcp_offset, elbow, accelerometer = _kinematics(ctl.arm.q.tobytes(),
                                                                          ctl.arm.X_flange_tcp.tobytes())
    drives = ctl.drives
    current, torque = list(drives.current), list(drives.torque)
    values = {
        "timestamp": ctl.time, "actual_q": list(ctl.arm.q), "target_q": list(ctl.arm.q), "actual_qd": list(ctl.arm.qd),
        "target_qd": list(ctl.arm.qd), "target_qdd": list(drives.qdd),
        "actual_current": current, "target_current": current, "joint_control_output": current,
        "target_moment": torque, "joint_temperatures": list(drives.temperature),
        "actual_joint_voltage": [JOINT_VOLTAGE_V if powered else 0.0] * 6,
        "actual_robot_current": (IDLE_CURRENT_A if powered else 0.0) + robot_power_w(ctl) / ARM_VOLTAGE_V,
        "actual_TCP_speed": list(ctl.arm.tcp_speed), "target_TCP_speed": list(ctl.arm.tcp_speed),
        "robot_mode": int(ctl.robot_mode), "safety_mode": safety,
        "safety_status": safety, "joint_mode": [joint_mode(ctl)] * 6,
        "robot_status_bits": powered | (ctl.program_running << 1),
        "safety_status_bits": safety_bits, "runtime_state": 4 if ctl.paused else 2 if ctl.program_running else 1,
        "speed_scaling": ctl.speed_fraction, "target_speed_fraction": ctl.speed_fraction,
        "actual_digital_output_bits": ctl.digital_out,
        "actual_configurable_digital_output_bits": (ctl.digital_out >> 8) & 0xFF,
        "actual_main_voltage": ARM_VOLTAGE_V, "actual_robot_voltage": ARM_VOLTAGE_V if powered else 0.0,
        "actual_execution_time": 0.3,
        "actual_TCP_pose": tcp_pose, "actual_tool_flange_pose": flange_pose, "tcp_offset": tcp_offset,
        "elbow_position": elbow, "actual_tool_accelerometer": accelerometer,
    }
    values["target_TCP_pose"] = values["actual_TCP_pose"]
    ctl.output_cache = (ctl.cycles, values)
    return values


@functools.lru_cache(maxsize=8)
def _kinematics(q: bytes, X_flange_tcp: bytes) -> tuple[tuple[float, ...], ...]:
    """The outputs that depend on the joints and the tool alone, kept while the arm stands still (most
    cycles; immutable, as every client of the cycle reads them). Arguments: the arrays' bytes (float64)."""
    frames = ur10.fk_frames(np.frombuffer(q))
    X_flange, X_tcp = frames[-1], np.frombuffer(X_flange_tcp).reshape(4, 4)
    return (to_pose(X_flange @ X_tcp), to_pose(X_flange), to_pose(X_tcp), tuple(map(float, frames[2][:3, 3])),
            # at rest the accelerometer reads gravity's reaction, in the flange frame
            tuple(map(float, X_flange[:3, :3].T @ [0.0, 0.0, GRAVITY_MPS2])))


def robot_power_w(ctl: Controller) -> float:
    """Mechanical power the joints deliver (W), drawn from the arm's 48 V supply."""
    return float(np.abs(ctl.drives.torque * ctl.arm.qd).sum())


def read_outputs(ctl: Controller, names: list[str], types: dict[str, str]) -> list:
    """Current values of an output recipe (`types`: name -> type); call with the controller's lock held."""
    values = cycle_outputs(ctl)
    out = []
    for name in names:
        if name in values:
            out.append(values[name])
        elif name.startswith(("output_int_register_", "input_int_register_")):
            regs = ctl.out_int if name.startswith("output") else ctl.in_int
            out.append(int(regs[int(name.rsplit("_", 1)[1])]))
        elif name.startswith(("output_double_register_", "input_double_register_")):
            regs = ctl.out_double if name.startswith("output") else ctl.in_double
            out.append(float(regs[int(name.rsplit("_", 1)[1])]))
        else:
            t = types[name]
            out.append([0] * w.WIDTH[t] if t in w.WIDTH else (False if t == "BOOL" else 0))
    return out
