"""The teaching service over the real broker with the FSM: the fingertip stream comes from a publisher on the
vision account (what the vision service sends), the commands from the keyboard through the FSM."""

from __future__ import annotations

import time

import numpy as np
import pytest

from shared import topics
from shared.bus import Bus
from shared.intent_client import IntentClient
from shared.messages import FingertipPose, FsmState, Intent, IntentSource, ModeEvent, TeachingProgress, TrackingState
from shared.program_store import ProgramStore
from shared.vocabulary import parse_phrase
from testbed.harness import bus_settings


@pytest.fixture
def teaching(broker, fsm, start_service, client, tmp_path):
    db = tmp_path / "programs.db"
    start_service("teaching", env={"NOCODE_DATABASE": str(db)})
    camera = Bus(bus_settings(broker.files), "cell1", "vision", persistent=False)
    camera.start(wait_s=10)
    rec = client().watch(topics.TEACHING_PROGRESS, "teaching").watch(topics.FSM_STATE, "fsm") \
        .watch(topics.MODE_EVENT, "teaching").start()
    with IntentClient(bus_settings(broker.files), "cell1") as keyboard:
        yield Teach(keyboard, camera, rec, ProgramStore(db))
    camera.close(publish_offline=False)


class Teach:
    def __init__(self, keyboard, camera, rec, store):
        self.keyboard, self.camera, self.rec, self.store = keyboard, camera, rec, store
        self.frame = 0

    def say(self, phrase: str):
        return self.keyboard.say(phrase)

    def given(self, phrase: str, given_at: float):
        """A command said at given_at that reaches the FSM only now (speech recognition, a busy machine)."""
        command, slots = parse_phrase(phrase)
        return self.keyboard.send(Intent(command=command, slots=slots, source=IntentSource.voice, text=phrase,
                                         given_at=given_at))

    def frames(self, points, tracking=TrackingState.tracked, in_target=True, rate_hz=100.0) -> list[float]:
        """Publishes frames captured now; returns their capture times."""
        stamps = []
        for p in points:
            self.frame += 1
            stamps.append(time.time())
            self.camera.publish(topics.FINGERTIP, FingertipPose(
                camera="sim", frame_number=self.frame, frame_stamp=self.frame / 30, captured_at=stamps[-1],
                tracking=tracking, in_target_frame=in_target, p_target=tuple(p) if in_target else None,
                confidence=0.9, latency_s=0.01, user="alice"))
            time.sleep(1 / rate_hz)
        return stamps

    def progress(self, predicate, timeout_s=5.0) -> TeachingProgress:
        return self.rec.wait_for(TeachingProgress, predicate, timeout_s)


def noisy(p, n, sigma=0.0003, seed=0):
    rng = np.random.default_rng(seed)
    return [np.asarray(p) + rng.normal(0, sigma, 3) for _ in range(n)]


def test_take_point_averages_stable_frames_and_saves_a_version(teaching):
    teaching.say("teaching mode")
    teaching.say("take point")
    teaching.frames(noisy([0.02, -0.1, 0.012], 15))
    done = teaching.progress(lambda p: p.command == "take_point" and p.ok)
    assert len(done.objects) == 1
    assert np.allclose(done.objects[0].points[0], [0.02, -0.1, 0.012], atol=0.0004)
    program = teaching.store.load(done.program)
    assert program.objects[0].frames == 10 and program.provenance.user == "alice"
    assert len(teaching.store.versions(done.program)) == done.version


@pytest.mark.parametrize("tracking,in_target,reason", [
    (TrackingState.lost, False, "not tracked"), (TrackingState.tracked, False, "no target frame")])
def test_take_point_is_refused_without_tracking_or_target_frame(teaching, tracking, in_target, reason):
    teaching.say("teaching mode")
    teaching.say("take point")
    teaching.frames([[0.0, -0.1, 0.012]] * 3, tracking=tracking, in_target=in_target)
    refused = teaching.progress(lambda p: p.command == "take_point" and not p.ok)
    assert reason in refused.feedback and refused.objects == []


def test_a_moving_finger_gives_no_point_until_it_holds_still(teaching):
    teaching.say("teaching mode")
    teaching.say("take point")
    teaching.frames([[0.002 * i, -0.1, 0.012] for i in range(20)])  # 2 mm per frame: never stable
    refused = teaching.progress(lambda p: p.command == "take_point" and not p.ok, timeout_s=6)
    assert "did not hold still" in refused.feedback


def test_begin_end_records_a_simplified_spline_and_delete_removes_it(teaching):
    teaching.say("teaching mode")
    teaching.say("begin spline")
    s = np.linspace(0, 1, 120)
    path = np.column_stack([0.1 * s - 0.05, -0.12 + 0.02 * np.sin(np.pi * s), np.full_like(s, 0.012)])
    teaching.frames(path + np.random.default_rng(2).normal(0, 0.0003, path.shape), rate_hz=200)
    teaching.say("end spline")
    done = teaching.progress(lambda p: p.command == "end" and p.ok)
    spline = done.objects[0]
    assert spline.kind == "spline" and spline.raw_points == 120 and 3 <= len(spline.points) <= 30
    teaching.say("delete")
    gone = teaching.progress(lambda p: p.command == "delete" and p.ok)
    assert gone.objects == []
    assert teaching.store.load(done.program, version=done.version).objects[0].kind == "spline"


def test_tracking_lost_while_recording_drops_the_spline_and_tells_the_fsm(teaching):
    teaching.say("teaching mode")
    teaching.say("begin spline")
    teaching.frames([[0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.frames([[0, 0, 0]], tracking=TrackingState.lost, in_target=False)
    interrupted = teaching.progress(lambda p: p.command == "begin" and not p.ok)
    assert "interrupted" in interrupted.feedback and interrupted.objects == []
    teaching.rec.wait_for(ModeEvent, lambda e: e.event == "recording_interrupted")
    teaching.rec.wait_for(FsmState, lambda s: s.mode == "teaching" and s.sub_state == "ready")


@pytest.mark.parametrize("ok, event", [(True, "calibration_finished"), (False, "command_failed")])
def test_the_vision_calibration_result_ends_calibrating_through_the_teaching_service(teaching, ok, event):
    """The FSM hears of the finger calibration from the mode service, like every other event."""
    from shared.messages import CalibrationResult

    teaching.say("teaching mode")
    teaching.say("calibrate")
    teaching.rec.wait_for(FsmState, lambda s: s.sub_state == "calibrating")
    teaching.camera.publish(topics.CALIBRATION, CalibrationResult(user="bob", ok=ok, reason="" if ok else "no hand"))
    assert teaching.rec.wait_for(ModeEvent, lambda e: e.event == event).mode == "teaching"
    teaching.rec.wait_for(FsmState, lambda s: s.mode == "teaching" and s.sub_state == "ready")
    teaching.progress(lambda p: p.command == "calibrate" and p.ok is ok)


def test_a_spline_is_cut_at_the_times_begin_and_end_were_said_not_when_they_arrive(teaching):
    """The commands reach the teaching service late (here after the frames that followed them): the spline
    holds exactly the frames captured between the two times the words were said."""
    teaching.say("teaching mode")
    before = teaching.frames([[-0.06, -0.1, 0.012]] * 5)
    s = np.linspace(0, 1, 40)
    path = np.column_stack([0.1 * s - 0.05, -0.12 + 0.02 * np.sin(np.pi * s), np.full_like(s, 0.012)])
    stamps = teaching.frames(path)
    teaching.given("begin spline", stamps[0])  # said as the path started, heard after it
    teaching.frames([[0.05, -0.08, 0.04 + 0.002 * i] for i in range(15)])  # the hand moves away
    assert before[-1] < stamps[0]
    teaching.given("end spline", stamps[-1])
    done = teaching.progress(lambda p: p.command == "end" and p.ok)
    assert done.objects[0].raw_points == len(path)
    raw = np.array(teaching.store.load(done.program).objects[0].raw)
    assert np.allclose(raw, path, atol=1e-9)


def test_a_spline_the_camera_missed_part_of_is_refused_and_a_pause_it_missed_is_not(teaching):
    """Frames dropped while the fingertip moved on (a busy computer): the robot would cut straight across
    what nobody saw. Frames dropped while it held still lose nothing."""
    teaching.say("teaching mode")
    teaching.say("begin spline")
    teaching.frames([[0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.frame += 15  # 15 frames missed, the fingertip 20 mm on
    teaching.frames([[0.039 + 0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.say("end spline")
    refused = teaching.progress(lambda p: p.command == "end" and not p.ok)
    assert "missed 15 frames while the fingertip moved 20 mm" in refused.feedback and refused.objects == []
    teaching.say("begin spline")
    teaching.frames([[0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.frame += 15
    teaching.frames([[0.019 + 0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.say("end spline")
    kept = teaching.progress(lambda p: p.command == "end" and p.ok)
    assert kept.objects[0].raw_points == 40


def test_tracking_lost_after_end_was_said_keeps_the_spline(teaching):
    teaching.say("teaching mode")
    teaching.say("begin spline")
    stamps = teaching.frames([[0.001 * i, -0.1, 0.012] for i in range(20)])
    teaching.frames([[0, 0, 0]], tracking=TrackingState.lost, in_target=False)  # after 'end', before it arrives
    teaching.given("end spline", stamps[-1])
    done = teaching.progress(lambda p: p.command == "end" and p.ok)
    assert done.objects[0].raw_points == 20


def test_take_point_given_twice_in_quick_succession_keeps_both_points(teaching):
    """Both 'take point's reach the service late, one right after the other: each averages the frames from
    when it was said, and the second does not discard the first."""
    teaching.say("teaching mode")
    first = teaching.frames(noisy([0.02, -0.1, 0.012], 12))
    teaching.frames([[0.02 + 0.004 * i, -0.1, 0.012] for i in range(1, 10)])  # to the next point
    second = teaching.frames(noisy([0.06, -0.1, 0.012], 12, seed=3))
    teaching.given("take point", first[0])
    teaching.given("take point", second[0])
    done = teaching.progress(lambda p: p.command == "take_point" and p.ok and len(p.objects) == 2)
    assert np.allclose(done.objects[0].points[0], [0.02, -0.1, 0.012], atol=0.0005)
    assert np.allclose(done.objects[1].points[0], [0.06, -0.1, 0.012], atol=0.0005)


def test_a_take_the_finger_leaves_before_holding_still_is_refused_not_taken_elsewhere(teaching):
    """The finger never held still where 'take point' was said, then held still 50 mm on: that spot is
    not the point meant, so nothing is taken there."""
    teaching.say("teaching mode")
    shaky = teaching.frames([[0.02 + 0.004 * (-1) ** i, -0.1, 0.012] for i in range(8)])
    teaching.frames(noisy([0.07, -0.1, 0.012], 15))
    teaching.given("take point", shaky[0])
    refused = teaching.progress(lambda p: p.command == "take_point" and not p.ok)
    assert "did not hold still" in refused.feedback and "moved on" in refused.feedback and refused.objects == []
