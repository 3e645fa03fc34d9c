"""The service runner and the keyboard tools as a user runs them: processes, exit codes, messages."""

import os
import signal
import subprocess
import sys

from shared import topics
from shared.commands import Mode
from shared.config import REPO_ROOT
from shared.messages import FsmState, ServiceStatus
from testbed.harness import ServiceProcess, bus_env
from tests.robot_support import eventually


def run(args, broker, timeout=60, **env):
    return subprocess.run([sys.executable, *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **bus_env(broker.files), **env})


def test_sigterm_stops_cleanly_and_says_offline(broker, client):
    fsm = ServiceProcess("fsm", broker.files).start()
    fsm.wait_online()
    rec = client().watch(topics.STATUS, "fsm").start()
    rec.wait_for(ServiceStatus, lambda s: s.availability == "online")
    fsm.process.send_signal(signal.SIGTERM)
    assert fsm.process.wait(10) == 0
    offline = rec.wait_for(ServiceStatus, lambda s: s.availability == "offline")
    assert offline.detail == "stopped"


def test_killed_service_is_reported_offline_by_its_last_will(broker, client):
    fsm = ServiceProcess("fsm", broker.files).start()
    fsm.wait_online()
    rec = client().watch(topics.STATUS, "fsm").start()
    fsm.process.kill()
    fsm.process.wait()
    assert rec.wait_for(ServiceStatus, lambda s: s.availability == "offline", timeout_s=40).detail == "connection lost"


def test_a_service_runs_every_thread_at_its_configured_priority(broker):
    """`nice` (the cameras' config sets -10): the threads libraries start on import as well as the service's."""
    fsm = ServiceProcess("fsm", broker.files, env={"NOCODE_NICE": "7"}).start()
    try:
        fsm.wait_online()
        threads = [int(t) for t in os.listdir(f"/proc/{fsm.process.pid}/task")]
        assert len(threads) > 1 and {os.getpriority(os.PRIO_PROCESS, t) for t in threads} == {7}
    finally:
        fsm.stop()


def test_a_service_that_crashes_in_native_code_leaves_its_stacks_in_its_log(broker):
    """A segmentation fault while the service builds (where a camera SDK or a model runtime would crash)."""
    crash = "\n".join(["import faulthandler",
                       "from services.fsm.config import FsmSettings",
                       "from shared.runner import run_service",
                       "def build_and_crash(settings, bus):",
                       "    faulthandler._sigsegv()",
                       "run_service(FsmSettings, build_and_crash)"])
    done = run(["-c", crash], broker, PYTHONFAULTHANDLER="")  # the runner's doing, not the environment's
    assert done.returncode == -signal.SIGSEGV
    assert "Fatal Python error: Segmentation fault" in done.stderr and "build_and_crash" in done.stderr, done.stderr


def test_bad_configuration_exits_2_with_the_reason(broker):
    done = run(["-m", "services.fsm"], broker, NOCODE_MIN_CONFIDENCE="7")
    assert done.returncode == 2
    assert "min_confidence: Input should be less than or equal to 1" in done.stderr


def test_service_waits_for_a_broker_that_is_not_there_yet(broker, client):
    broker.stop()
    fsm = ServiceProcess("fsm", broker.files).start()
    try:
        # a busy machine takes seconds to import the service: wait for what it says, not a fixed time
        retrying = eventually(lambda: "unreachable; retrying" in fsm.output() or fsm.process.poll() is not None,
                              timeout_s=60, poll_s=0.1)
        assert fsm.process.poll() is None, f"the service gave up without a broker:\n{fsm.output()}"
        assert retrying, f"no retry said within 60 s:\n{fsm.output()}"
        broker.start()
        fsm.wait_online()
    finally:
        fsm.stop()


def test_nocode_say_and_state(broker, fsm):
    said = run(["-m", "services.cli", "say", "teaching", "mode"], broker)
    assert said.returncode == 0, said.stderr
    assert "✓ teaching mode → teaching / ready" in said.stdout
    refused = run(["-m", "services.cli", "say", "play"], broker)
    assert refused.returncode == 1 and "'play' is not available in teaching mode (ready)" in refused.stdout
    nonsense = run(["-m", "services.cli", "say", "make", "coffee"], broker)
    assert nonsense.returncode == 1 and "is not a command" in nonsense.stdout
    state = run(["-m", "services.cli", "state"], broker)
    assert state.stdout.startswith("[teaching / ready] allowed: help, home, calibrate")


def test_nocode_prompt_reads_commands_from_stdin(broker, fsm):
    done = subprocess.run([sys.executable, "-m", "services.cli", "prompt"], cwd=REPO_ROOT, capture_output=True,
                          text=True, timeout=60, input="playback mode\nhelp\nhome\n",
                          env={**os.environ, **bus_env(broker.files)})
    assert done.returncode == 0, done.stderr
    assert "✓ playback mode → playback / ready" in done.stdout
    assert "help in playback / ready:" in done.stdout and "set speed" in done.stdout
    assert done.stdout.rstrip().endswith(
        "[idle] allowed: help, home, teaching_mode, teleoperation_mode, playback_mode, robot_calibration_mode")


def test_nocode_without_broker_is_a_clear_error(broker):
    broker.stop()
    done = run(["-m", "services.cli", "state"], broker, NOCODE_REPLY_TIMEOUT_S="1")
    assert done.returncode == 2
    assert "did not accept account 'cell1.cli'" in done.stderr


def test_scripted_demo_session_runs_through_every_mode(broker, fsm, client):
    rec = client().watch(topics.FSM_STATE, "fsm").start()
    done = run(["-m", "testbed.demo", "--pace", "0", "--no-camera", "--no-robot"], broker)
    assert done.returncode == 0, done.stderr
    assert "'playback mode' is not available in teaching mode (recording): say 'end spline'" in done.stdout
    assert "out of range: allowed 1-100 percent" in done.stdout
    assert done.stdout.rstrip().endswith("demo: done")
    visited = {(s.mode, s.sub_state) for s in rec.of(FsmState)}
    assert {(Mode.teaching, "recording"), (Mode.teleoperation, "unlocked"), (Mode.playback, "playing")} <= visited
