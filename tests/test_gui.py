"""The operator's page in a real Chromium against the real suite: broker, FSM, teaching, vision on a recording,
voice on generated speech (push-to-talk), the simulated UR10 and its bridge, and the GUI service. What the
page shows is checked against what the services publish; what the page's buttons do, on the bus and the
robot. Screenshots of each mode go to build/gui/."""

from __future__ import annotations

import re
import time

import pytest

from shared import topics
from shared.bus import Bus
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from shared.intent_client import IntentClient
from shared.messages import (
    FsmState,
    Header,
    Intent,
    IntentSource,
    RobotOutcome,
    RobotState,
    SafetyState,
    TalkButton,
    TeachingProgress,
)
from shared.robot_client import RobotClient
from testbed.gui import SCREENSHOTS, GuiCell, launch_chromium, open_page, skip_tutorial
from testbed.harness import bus_settings
from testbed.tasks import TASKS, recording
from testbed.vision.synthetic import FixturesMissing
from tests.conftest import Recorder
from tests.voice_support import stream

playwright_api = pytest.importorskip("playwright.sync_api")
expect = playwright_api.expect
expect.set_options(timeout=10_000)  # the page's answer on a busy machine: CI's showed a line after 5 s

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    root = tmp_path_factory.mktemp("gui")
    try:
        rec_path = recording(TASKS["a"](), REPO_ROOT / "build" / "recordings" / "tasks")
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    audio = root / "audio"
    stream(["help"], root / "voices", audio / "help.wav", gap_s=1.5)
    # the page is what is tested: the camera at its nice -10 (1.5 of this 2-core machine's cores for a
    # recording's frames) left the GUI and the browser so little that CI's page loads timed out at 30 s
    with GuiCell(root / "cell", rec_path, audio, camera_nice=0) as cell:
        yield cell


@pytest.fixture(scope="module")
def browser(cell):
    with playwright_api.sync_playwright() as p:
        browser = launch_chromium(p)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def tabs(browser):
    """The tabs of one browser: each test's page is a new tab, the page's scripts come from its cache."""
    context = browser.new_context()
    yield context
    context.close()


@pytest.fixture
def bus(cell):
    rec = Recorder(Bus(bus_settings(cell.broker.files), "cell1", "cli", persistent=False))
    rec.watch(topics.FSM_STATE, "fsm").watch(topics.INTENT, "gui").watch(topics.TALK, "gui") \
        .watch(topics.ROBOT_STATE, "robot_bridge").watch(topics.TEACHING_PROGRESS, "teaching").start()
    with IntentClient(bus_settings(cell.broker.files), "cell1") as keyboard:
        rec.keyboard = keyboard
        keyboard.send(Intent(command=Command.home, source=IntentSource.keyboard))  # each test starts in idle
        rec.wait_for(FsmState, lambda s: s.mode is Mode.idle)
        yield rec
    rec.bus.close(publish_offline=False)


@pytest.fixture
def page(tabs, cell):
    page = open_page(tabs, cell.url)
    yield page
    page.close()


def state_of(page):
    return page.get_by_test_id("fsm-state")


def enter(page, command: str) -> None:
    page.get_by_test_id(f"cmd-{command}").click()
    skip_tutorial(page)


def test_the_page_shows_idle_and_a_button_changes_the_fsm(page, bus):
    expect(state_of(page)).to_have_text("idle")
    expect(page.get_by_test_id("service-fsm")).to_have_attribute("data-online", "true")
    page.screenshot(path=SCREENSHOTS / "idle.png")
    enter(page, "teaching_mode")
    intent = bus.wait_for(Intent, lambda i: i.command is Command.teaching_mode)
    assert intent.source is IntentSource.gui and intent.header.source == "gui"
    bus.wait_for(FsmState, lambda s: s.mode is Mode.teaching)
    expect(state_of(page)).to_have_text("teaching · ready")
    expect(page.get_by_test_id("cmd-take_point")).to_be_visible()  # the buttons follow the allowed commands
    expect(page.get_by_test_id("cmd-teaching_mode")).to_be_hidden()


def test_a_command_typed_on_the_cli_shows_in_the_state_and_in_commands_heard(page, bus):
    bus.keyboard.say("playback mode")
    expect(state_of(page)).to_have_text(re.compile(r"^playback"))
    expect(page.get_by_test_id("heard").get_by_text("keyboard: “playback mode” → accepted").first).to_be_visible()
    bus.keyboard.say("home")
    bus.keyboard.say("play")  # not allowed in idle
    expect(page.get_by_test_id("heard").get_by_text(re.compile("keyboard: “play” → rejected")).first).to_be_visible()


def test_a_command_the_fsm_refuses_as_stale_is_shown_with_the_reason(page, bus):
    stale = Intent(command=Command.teaching_mode, source=IntentSource.keyboard)
    stale = stale.model_copy(update={"header": Header(source="cli", seq=1, stamp=time.time() - 10)})
    bus.bus.publish_raw(topics.INTENT.topic("cell1", "cli"), stale.model_dump_json().encode()).wait_for_publish(5)
    line = re.compile("fsm refused: “intent from cli” → refused · stale 'intent'")
    expect(page.get_by_test_id("heard").get_by_text(line).first).to_be_visible()
    expect(state_of(page)).to_have_text("idle")


def test_take_point_counts_the_point_and_draws_it_in_the_3d_view(page, bus, cell):
    enter(page, "teaching_mode")
    bus.wait_for(FsmState, lambda s: s.mode is Mode.teaching)
    scene_id = page.get_by_test_id("scene").get_attribute("id")
    points = (f"[...getElement({scene_id[1:]}).objects.values()]"
              ".filter(o => o.mesh && o.mesh.name === 'taught point').length")
    assert page.evaluate(points) == 0
    # the recorded finger moves between holds: a refusal is answered and repeated, for up to a minute (six
    # tries in 7.5 s all fell on a move in one run on a slow machine)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        bus.clear()
        page.get_by_test_id("cmd-take_point").click()
        taken = bus.wait_for(TeachingProgress, lambda p: p.command is Command.take_point, timeout_s=15)
        if taken.ok:
            break
        time.sleep(0.5)
    expect(page.get_by_test_id("teaching")).to_have_attribute("data-points", "1")
    expect(page.get_by_test_id("scene-caption")).to_have_attribute("data-points", "1")
    page.wait_for_function(f"{points} === 1")  # the sphere is in the three.js scene
    expect(page.get_by_test_id("tracking")).to_have_attribute("data-tracking", re.compile("tracked|predicted|lost"))
    expect(page.get_by_test_id("view-teaching-status")).to_have_text(re.compile(r"^live · frame \d+"))
    page.screenshot(path=SCREENSHOTS / "teaching.png")
    download = page.request.get(f"{cell.url}programs/{taken.program}.json")  # the library's download
    assert download.ok and download.json()["objects"][0]["kind"] == "point"


def test_push_to_talk_lets_the_voice_service_hear_and_the_utterance_is_shown(page, bus):
    talk = page.get_by_test_id("talk")
    talk.hover()
    page.mouse.down()
    bus.wait_for(TalkButton, lambda t: t.pressed)
    try:
        said = re.compile(r"voice heard: “help\.?” → intent · confidence", re.I)
        heard = page.get_by_test_id("heard").get_by_text(said)
        expect(heard.first).to_be_visible(timeout=30_000)
    finally:
        page.mouse.up()
    bus.wait_for(TalkButton, lambda t: not t.pressed)
    expect(page.get_by_test_id("heard").get_by_text(re.compile("voice: “help.*” → help", re.I)).first).to_be_visible()


def test_two_browsers_see_the_same_state(browser, cell, page, bus):
    other = open_page(browser, cell.url, 390, 844)  # a phone beside the cell
    try:
        enter(page, "playback_mode")
        expect(state_of(other)).to_have_text(re.compile("^playback"))
        expect(other.get_by_test_id("estop")).to_be_in_viewport()
        other.screenshot(path=SCREENSHOTS / "phone.png", full_page=False)
    finally:
        other.close()


def test_every_mode_has_its_screen(page, bus):
    for command, name in (("playback_mode", "playback"), ("robot_calibration_mode", "robot_calibration")):
        enter(page, command)
        expect(state_of(page)).to_have_attribute("data-mode", name)
        page.screenshot(path=SCREENSHOTS / f"{name}.png", full_page=True)
        page.get_by_test_id("cmd-home").click()
        expect(state_of(page)).to_have_text("idle")


def test_the_teleoperation_screen_shows_the_hand_the_locked_box_and_the_offset(page, bus, cell):
    from testbed.harness import ServiceProcess
    from testbed.teleop import square_recording

    try:
        path, _truth = square_recording(REPO_ROOT / "build" / "recordings" / "teleop")
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    started = [ServiceProcess("vision_teleop", cell.broker.files, env={
        "NOCODE_SOURCE__PATH": str(path), "NOCODE_SOURCE__LOOP": "true", "NOCODE_PREVIEW__RATE_HZ": "10",
        "NOCODE_NICE": "0"}).start(),  # as the teaching camera's (the cell fixture)
        ServiceProcess("teleop", cell.broker.files).start()]
    try:
        for proc in started:
            proc.wait_online(timeout_s=60)
        enter(page, "teleoperation_mode")
        expect(page.get_by_test_id("view-teleop-status")).to_have_text(re.compile("^live"), timeout=30_000)
        for _attempt in range(10):  # the recorded hand leaves the view between loops: lock when it is there
            page.get_by_test_id("cmd-lock").click()
            try:
                expect(page.get_by_test_id("teleop")).to_have_text(re.compile("teleop: locked"), timeout=3_000)
                break
            except AssertionError:
                continue
        expect(page.get_by_test_id("teleop")).to_have_text(re.compile("teleop: locked"))
        page.screenshot(path=SCREENSHOTS / "teleoperation.png", full_page=True)
        for _attempt in range(3):
            # the recorded hand leaves the view, which allows 'lock' again and redraws the buttons: in one run
            # on a slow machine no 'home' left the page clicked about then (the button clicked was the one
            # redrawn); in another no idle came within 30 s of a 'home' that left the page (the FSM refuses
            # one older than 2 s when it reads it). A person clicks again, and so does the test
            page.get_by_test_id("cmd-home").click()
            try:
                expect(state_of(page)).to_have_text("idle", timeout=15_000)
                break
            except AssertionError:
                continue
        expect(state_of(page)).to_have_text("idle")
    finally:
        for proc in started:
            proc.stop()


def test_the_estop_button_stops_the_robot(page, bus):
    robot = RobotClient(bus.bus)
    start = robot.wait_state(20).tcp_pose
    # 15 s of the controller's time: on a busy machine the click's way through the page takes seconds, and a
    # simulated controller that fell behind catches up faster than the wall clock
    move = robot.send({"kind": "move_to", "pose": [start[0], start[1], start[2] - 0.3, *start[3:]],
                       "speed_mps": 0.02, "acceleration_mps2": 0.5})
    bus.wait_for(RobotState, lambda s: s.moving, timeout_s=10)
    page.get_by_test_id("estop").click()
    assert move.result(60).outcome is RobotOutcome.stopped
    bus.wait_for(RobotState, lambda s: s.safety is SafetyState.protective_stop and not s.moving)
    expect(page.get_by_test_id("robot")).to_have_attribute("data-safety", "protective_stop")
    assert robot.send({"kind": "reset_stop"}).result(10).outcome is RobotOutcome.done


def test_a_camera_that_stops_is_shown_as_not_live(page, cell):
    expect(page.get_by_test_id("view-teaching-status")).to_have_text(re.compile("^live"))
    vision = cell.process("vision")
    vision.stop()
    cell.procs.remove(vision)
    try:
        expect(page.get_by_test_id("view-teaching-status")).to_have_attribute("data-stale", "true", timeout=10_000)
        expect(page.get_by_test_id("view-teaching-status")).to_have_text(re.compile("NO PICTURE"))
        expect(page.get_by_test_id("service-vision")).to_have_attribute("data-online", "false")
    finally:
        cell.procs.append(type(vision)("vision", cell.broker.files, env=cell.vision_env()).start())
    expect(page.get_by_test_id("view-teaching-status")).to_have_text(re.compile("^live"), timeout=60_000)


def test_broker_gone_is_shown_at_once_and_the_page_recovers_without_a_reload(page, cell, bus):
    expect(page.get_by_test_id("banner")).to_be_hidden()
    cell.broker.stop()
    try:
        expect(page.get_by_test_id("banner")).to_have_text(re.compile("Disconnected from the broker"))
        expect(page.get_by_test_id("broker")).to_have_text("broker disconnected")
    finally:
        cell.broker.start()
    expect(page.get_by_test_id("banner")).to_be_hidden(timeout=30_000)
    enter(page, "teaching_mode")
    expect(state_of(page)).to_have_text("teaching · ready", timeout=15_000)


def test_beyond_loopback_the_page_asks_for_the_operator_password(browser, cell, tmp_path):
    from shared.broker import free_port
    from testbed.harness import ServiceProcess

    secret = tmp_path / "operator.password"
    secret.write_text("correct horse battery staple\n")
    port = free_port()
    gui = ServiceProcess("gui", cell.broker.files, cell="cell2", env={  # its own cell: one GUI per cell
        "NOCODE_HOST": "0.0.0.0", "NOCODE_PORT": str(port), "NOCODE_OPERATOR_PASSWORD_FILE": str(secret),
        "NOCODE_DATABASE": str(cell.database)}).start()
    try:
        gui.wait_online(timeout_s=60)  # online once its web server serves
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        expect(page).to_have_url(re.compile("/login"))
        assert page.get_by_test_id("fsm-state").count() == 0
        password = page.locator('input[data-testid="password"], [data-testid="password"] input')
        password.fill("wrong")
        page.keyboard.press("Enter")
        expect(page.get_by_text("wrong password")).to_be_visible(timeout=15_000)
        password.fill("correct horse battery staple")
        page.keyboard.press("Enter")
        expect(page.get_by_test_id("fsm-state")).to_be_visible(timeout=15_000)  # a busy machine: seconds
        page.close()
    finally:
        gui.stop()
