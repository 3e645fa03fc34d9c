"""Helpers for tests against the simulated UR10: a simulator process on its own loopback address, and the
real ur_rtde clients, created only after a socket probe (their constructors block for ever otherwise)."""

from __future__ import annotations

import contextlib
import faulthandler
import time

from services.robot_bridge.ur_backend import probe
from shared.config import REPO_ROOT
from testbed.harness import ServiceProcess
from testbed.loopback import free_controller_host

HANG_S = 120  # a ur_rtde call that blocks this long aborts the run with a traceback (it holds the GIL)


HANG_LOG = REPO_ROOT / "build" / "test-hang.log"  # pytest captures stderr: the traceback goes here


@contextlib.contextmanager
def hang_guard(seconds: float = HANG_S):
    HANG_LOG.parent.mkdir(parents=True, exist_ok=True)
    with open(HANG_LOG, "a") as log:
        faulthandler.dump_traceback_later(seconds, exit=True, file=log)
        try:
            yield
        finally:
            faulthandler.cancel_dump_traceback_later()


def start_sim(files, cell: str = "cell1", env: dict | None = None) -> tuple[ServiceProcess, str]:
    host = free_controller_host()
    proc = ServiceProcess("sim_robot", files, cell=cell, env={"NOCODE_HOST": host, **(env or {})}).start()
    proc.wait_online()
    probe(host, 5.0)
    return proc, host


def clients(host: str):
    import rtde_control
    import rtde_io
    import rtde_receive

    probe(host, 5.0)
    with hang_guard():
        receive = rtde_receive.RTDEReceiveInterface(host)
        control = rtde_control.RTDEControlInterface(host)
        io = rtde_io.RTDEIOInterface(host)
    return receive, control, io


def eventually(check, timeout_s: float = 1.0, poll_s: float = 0.002) -> bool:
    """True once check() is; False after timeout_s (the controller runs at 125 Hz: a change shows up a few
    ms later)."""
    deadline = time.monotonic() + timeout_s
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True


def controller_wait(receive, seconds: float, during=None, guard_s: float = 60.0, until=None) -> None:
    """Wait `seconds` of the controller's time (its RTDE timestamp), calling during() meanwhile: on a busy
    machine the simulated controller falls behind the wall clock and catches up, so a motion's length follows
    its time, not a wall-clock sleep. until(): ends the wait once true (what a command did shows: the time
    counts from the newest package this process has read, which a starved test process reads late, so a
    command sent now may take effect after that time plus `seconds`). guard_s (wall) only ends a wait on a
    controller that stopped."""
    end = receive.getTimestamp() + seconds
    deadline = time.monotonic() + guard_s
    while receive.getTimestamp() < end and not (until is not None and until()):
        if time.monotonic() > deadline:
            raise TimeoutError(f"the controller's clock did not advance {seconds:g} s in {guard_s:g} s")
        if during is not None:
            during()
        time.sleep(0.002)
