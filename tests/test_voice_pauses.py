"""Answering sooner: the speech so far is recognised at a pause while the hangover decides whether the user
has finished, and used only when no speech came after it. And audio from a named pipe (a microphone behind
another program), whose sample clock gives the times a command was spoken."""

import os
import threading
import time
from collections import Counter

import numpy as np
import pytest

from services.voice.audio import AudioError, PipeSource, read_wav
from services.voice.config import AudioConfig, AudioKind, EngineConfig, VadConfig, VoiceSettings
from services.voice.engines import Transcript, WhisperEngine
from services.voice.handlers import VoiceService
from services.voice.vad import Endpointer
from shared import topics
from shared.bus import Bus
from shared.commands import Command, Mode
from shared.messages import FsmState, Intent, Utterance
from shared.vocabulary import load_vocabulary
from testbed.harness import bus_settings
from testbed.voice.synth import RATE, write_wav
from tests.voice_support import spoken


@pytest.fixture(scope="module")
def audio_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("pauses")


def frames_of(samples):
    return (samples[i:i + 480] for i in range(0, len(samples) - 479, 480))


def words(text: str, audio_dir) -> np.ndarray:
    """The synthesised words alone, without silence before or after them."""
    spoken(text, audio_dir)
    samples = read_wav(audio_dir / "raw" / f"{'_'.join(text.split())}_espeak_en-us.wav")
    loud = np.nonzero(np.abs(samples) > 300)[0]
    return samples[loud[0]:loud[-1] + 1]


def silence(seconds: float) -> np.ndarray:
    return np.zeros(int(seconds * RATE), np.int16)


def test_a_pause_yields_the_speech_so_far_before_the_utterance_ends(audio_dir):
    samples = np.concatenate([spoken("take point", audio_dir), silence(1.0), spoken("begin", audio_dir)])
    everything = list(Endpointer(VadConfig()).utterances(frames_of(samples), pauses=True))
    # the pause, the point where a whole command may end early, the end
    assert [(u.final, u.early) for u in everything] == [(False, False), (False, True), (True, False)] * 2
    early, heard = [u for u in everything if u.early], [u for u in everything if not u.early]
    cfg = VadConfig()
    frame = cfg.frame_ms * RATE // 1000
    pause_frames = cfg.speculate_ms // cfg.frame_ms
    filler = (cfg.hangover_ms // cfg.frame_ms - pause_frames) * frame
    for guess, final in (heard[0:2], heard[2:4]):
        # the same speech cut 90 ms into the silence instead of after the 400 ms hangover, and as long as the
        # final: those 90 ms of silence repeated for the rest of the hangover
        cut = len(final.audio) - filler
        assert len(guess.audio) == len(final.audio) and np.array_equal(final.audio[:cut], guess.audio[:cut])
        pause = guess.audio[cut - pause_frames * frame:cut]
        assert np.array_equal(guess.audio[cut:], np.resize(pause, filler))
        assert guess.spoken_to == final.spoken_to
    finals = list(Endpointer(VadConfig()).utterances(frames_of(samples)))
    assert len(finals) == 2 and all(np.array_equal(a.audio, b.audio) for a, b in zip(finals, heard[1::2]))
    for checkpoint, final in zip(early, heard[1::2]):  # the speech so far, no more silence than early_end_ms
        assert checkpoint.spoken_to == final.spoken_to
        assert np.array_equal(checkpoint.audio, final.audio[:len(checkpoint.audio)])
        silent_frames = (len(final.audio) - len(checkpoint.audio)) // frame
        assert silent_frames == cfg.hangover_ms // cfg.frame_ms - -(-cfg.early_end_ms // cfg.frame_ms)


def test_speech_after_a_pause_makes_its_guess_stale(audio_dir):
    samples = np.concatenate([silence(0.5), words("set speed", audio_dir), silence(0.2),
                              words("fifty percent", audio_dir), silence(1.0)])
    heard = list(Endpointer(VadConfig()).utterances(frames_of(samples), pauses=True))
    guesses, finals = [u for u in heard if not u.final], [u for u in heard if u.final]
    assert len(finals) == 1 and len(guesses) >= 2
    assert guesses[0].spoken_to < finals[0].spoken_to == guesses[-1].spoken_to


class CountingWhisper:
    """The bundled Whisper, with the length of every audio it was given, and the audio."""

    name = "whisper"

    def __init__(self):
        self.whisper = WhisperEngine(EngineConfig(), load_vocabulary())
        self.calls: list[int] = []
        self.audio: list[np.ndarray] = []

    def transcribe(self, audio, expected=None, quick=False):
        self.calls.append(len(audio))
        self.audio.append(np.array(audio))
        return self.whisper.transcribe(audio, expected, quick)

    def closest(self, heard, phrases):
        return self.whisper.closest(heard, phrases)


@pytest.fixture(scope="module")
def counting():
    return CountingWhisper()


class MishearingPauses(CountingWhisper):
    """The bundled Whisper, but a pause's guess (its audio ends in 90 ms repeated) is heard as 'only y, y',
    as one machine's int8 arithmetic heard an espeak 'only x' there: a command that may go on."""

    def transcribe(self, audio, expected=None, quick=False):
        heard = super().transcribe(audio, expected, quick)
        return Transcript("only y, y", 0.9) if quick and not heard.no_speech else heard


def run_service(broker, client, counting, path, state: FsmState | None = None, vad: VadConfig | None = None):
    """state: the FSM's, as if it had been published (None: not known, every command heard is sent on)."""
    rec = client().watch(topics.UTTERANCE, "voice").watch(topics.INTENT, "voice").start()
    bus = Bus(bus_settings(broker.files), "cell1", "voice", persistent=False)
    settings = VoiceSettings(audio=AudioConfig(kind=AudioKind.file, path=path, real_time=False), vad=vad or VadConfig())
    service = VoiceService(settings, bus, recognizer=counting)
    if state is not None:
        service.on_state(state, "")
    counting.calls.clear()
    counting.audio.clear()
    sent = Counter()
    publish = bus.publish

    def counted(channel, msg):
        sent[type(msg)] += 1
        return publish(channel, msg)

    bus.publish = counted
    bus.start(wait_s=10)
    try:
        service.start()
        service.thread.join(60)
        assert not service.thread.is_alive(), "the service still read its file after 60 s"
        assert sent[Utterance] > 0, "the service heard nothing in the file"
        for model in (Intent, Utterance):  # published before the thread ended, maybe not yet delivered
            rec.wait_count(model, sent[model], timeout_s=30)
    finally:
        service.stop()
        bus.close(publish_offline=False)
    return rec


def test_the_guess_made_at_the_pause_is_the_answer(broker, client, counting, audio_dir):
    samples = np.concatenate([spoken("take point", audio_dir), silence(1.0)])
    # a microphone's hiss: the guess (the pause's 90 ms repeated) and the final utterance differ sample by sample
    hiss = np.random.default_rng(5).normal(0.0, 20.0, len(samples))
    samples = np.clip(samples + hiss, -32768, 32767).astype(np.int16)
    guess, final = (u for u in Endpointer(VadConfig()).utterances(frames_of(samples), pauses=True) if not u.early)
    assert not np.array_equal(guess.audio, final.audio)
    rec = run_service(broker, client, counting, write_wav(audio_dir / "one.wav", samples))
    assert [i.command for i in rec.of(Intent)] == [Command.take_point]
    # recognised once, at the pause: not again after the hangover
    assert counting.calls == [len(guess.audio)] and np.array_equal(counting.audio[0], guess.audio)


def test_a_guess_the_fast_path_cannot_decide_is_recognised_again_at_the_end(broker, client, counting, audio_dir):
    samples = np.concatenate([spoken("take point", audio_dir), silence(1.0)])
    guess, final = (u for u in Endpointer(VadConfig()).utterances(frames_of(samples), pauses=True) if not u.early)
    counting.whisper.LOOP_TOKENS, counting.whisper.LOOP_TOKENS_PER_S = 1, 0  # every spliced decoding a loop
    try:
        rec = run_service(broker, client, counting, write_wav(audio_dir / "undecided.wav", samples))
    finally:
        del counting.whisper.LOOP_TOKENS, counting.whisper.LOOP_TOKENS_PER_S
    assert [i.command for i in rec.of(Intent)] == [Command.take_point]  # the whole window's, after the hangover
    assert counting.calls == [len(guess.audio), len(final.audio)]


def test_a_guess_made_stale_by_more_speech_is_not_the_answer(broker, client, counting, audio_dir):
    path = write_wav(audio_dir / "two.wav", np.concatenate([
        silence(0.5), words("set speed", audio_dir), silence(0.2), words("fifty percent", audio_dir), silence(1.0)]))
    rec = run_service(broker, client, counting, path)
    intents = rec.of(Intent)
    # 'set speed' alone (the first pause's guess) would have been refused for want of a number
    assert [(i.command, i.slots.get("value")) for i in intents] == [(Command.set_speed, 50.0)]
    assert len(counting.calls) >= 2 and counting.calls[-1] > counting.calls[0]


def test_a_pipe_source_reads_the_samples_written_and_ends_with_the_writer(tmp_path):
    fifo = tmp_path / "mic"
    os.mkfifo(fifo)
    written = (np.arange(480 * 10 + 100) % 3000 - 1500).astype(np.int16)

    def write():
        with open(fifo, "wb") as pipe:
            pipe.write(written.astype("<i2").tobytes())

    writer = threading.Thread(target=write)
    writer.start()
    frames = list(PipeSource(fifo).frames(30))
    writer.join(5)
    assert len(frames) == 10 and np.array_equal(np.concatenate(frames), written[:4800])
    with pytest.raises(AudioError, match=r"not a named pipe .*mkfifo"):
        PipeSource(tmp_path)


def test_the_voice_service_on_a_pipe_drives_the_fsm_and_stamps_the_time_spoken(start_service, client, audio_dir,
                                                                                tmp_path):
    from testbed.voice.dialog import Speaker

    fifo = tmp_path / "mic"
    os.mkfifo(fifo)
    rec = client().watch(topics.FSM_STATE, "fsm").watch(topics.INTENT, "voice").start()
    start_service("fsm")
    speaker = Speaker(fifo, None)  # silence, and speech when said, at a microphone's pace
    speaker.start()
    try:
        start_service("voice", env={"NOCODE_AUDIO__KIND": "pipe", "NOCODE_AUDIO__PATH": str(fifo)})
        time.sleep(0.5)
        ended = speaker.say(spoken("teaching mode", audio_dir))
        intent = rec.wait_for(Intent, timeout_s=30)
        rec.wait_for(FsmState, lambda s: s.mode is Mode.teaching, timeout_s=10)
    finally:
        speaker.closing.set()
    assert intent.command is Command.teaching_mode
    # the sample clock of the pipe: the end of the last voiced frame, next to the last loud sample written
    assert abs(intent.given_until - ended) < 0.25


def checkpoints(samples) -> str:
    """What the endpointer yields for the samples: p a pause, E an early end's chance, H a chance to hold it
    open where the babble rules would end it, F an utterance's end."""
    return "".join("F" if u.final else "E" if u.early else "H" if u.ending else "p"
                   for u in Endpointer(VadConfig()).utterances(frames_of(samples), pauses=True))


TEACHING = FsmState(mode=Mode.teaching, sub_state="teaching", allowed_commands=list(Command), since=0.0)


def test_a_whole_command_ends_before_the_hangover(broker, client, counting, audio_dir):
    """The gap is shorter than the 400 ms hangover: without the early end both would be one utterance, "help
    take point", which is no command. The file is read faster than real time, so this
    holds only because the early end waits for the pause's recognition instead of racing it."""
    samples = np.concatenate([silence(0.5), words("help", audio_dir), silence(0.3), words("take point", audio_dir),
                              silence(1.0)])
    assert checkpoints(samples) == "pEpEF", "one utterance, silent long enough for an early end after 'help'"
    rec = run_service(broker, client, counting, write_wav(audio_dir / "early.wav", samples), TEACHING)
    assert [i.command for i in rec.of(Intent)] == [Command.help, Command.take_point], \
        [u.text for u in rec.of(Utterance)]
    assert len(counting.calls) == 2  # each recognised once, at its pause


def test_a_command_another_phrase_goes_on_from_waits_for_the_hangover(broker, client, counting, audio_dir):
    """"only x" is a whole command, but "only x and y" is another: after a gap in which "help" would have
    ended, the user says the rest, and the command is the longer one."""
    samples = np.concatenate([silence(0.5), words("only x", audio_dir), silence(0.36), words("and y", audio_dir),
                              silence(1.0)])
    assert checkpoints(samples) == "pEpEF", "one utterance, silent long enough for an early end after 'only x'"
    state = FsmState(mode=Mode.teleoperation, sub_state="translating", allowed_commands=list(Command), since=0.0)
    rec = run_service(broker, client, counting, write_wav(audio_dir / "longer.wav", samples), state)
    assert [i.command for i in rec.of(Intent)] == [Command.axes_xy], [u.text for u in rec.of(Utterance)]


def test_no_utterance_ends_early_while_people_may_talk_behind_the_user(audio_dir):
    """With webrtcvad the babble rules always apply (it cannot tell the user from people behind them), and
    a pause in their talk must not end a fragment of it that sounds like a command: the hangover decides."""
    samples = np.concatenate([silence(0.5), words("help", audio_dir), silence(0.3), words("take point", audio_dir),
                              silence(1.0)])
    assert "E" in checkpoints(samples)
    heard = list(Endpointer(VadConfig(detector="webrtc")).utterances(frames_of(samples), pauses=True))
    assert any(u.final for u in heard) and not any(u.early for u in heard)


BABBLE_RULES = VadConfig(babble_when_heard=False)  # Silero with the babble rules always on: people talk all day
TRANSLATING = FsmState(mode=Mode.teleoperation, sub_state="translating", allowed_commands=list(Command), since=0.0)


def test_an_utterance_the_babble_rules_would_end_goes_on_if_held(audio_dir):
    """'only x', 0.6 s without speech (past the 400 ms hangover), 'and y': held where it would end, it is one
    utterance; held in vain, it ends babble_hold_ms later with the same speech; not held, it ends there."""
    split = np.concatenate([silence(0.5), words("only x", audio_dir), silence(0.6), words("and y", audio_dir),
                            silence(1.5)])
    alone = np.concatenate([silence(0.5), words("only x", audio_dir), silence(1.5)])

    def finals(samples, hold: bool):
        endpointer = Endpointer(BABBLE_RULES)
        heard = []
        for u in endpointer.utterances(frames_of(samples), pauses=True):
            if u.ending and hold:
                endpointer.hold()
            heard.append(u)
        return [u for u in heard if u.final], [u for u in heard if u.ending]

    not_held, endings = finals(split, hold=False)
    assert len(not_held) == 2 and len(endings) == 2  # each would end where the babble rules end it
    held, endings = finals(split, hold=True)
    assert len(held) == 1 and len(endings) == 1  # held once; what follows the hold ends it
    assert held[0].held and not any(u.held for u in not_held)
    assert held[0].spoken_from == not_held[0].spoken_from and held[0].spoken_to == not_held[1].spoken_to
    (once,), _ = finals(alone, hold=False)
    (in_vain,), _ = finals(alone, hold=True)
    assert in_vain.spoken_to == once.spoken_to
    extra = len(in_vain.audio) - len(once.audio)
    assert extra == BABBLE_RULES.babble_hold_ms // BABBLE_RULES.frame_ms * 480
    assert np.array_equal(in_vain.audio[:len(once.audio)], once.audio)
    assert checkpoints(split) == "pEFpEF", "where the babble rules do not apply nothing is held: the hangover ends it"


def test_a_command_cut_where_the_babble_rules_end_it_is_taken_whole(broker, client, counting, audio_dir):
    """Where people may talk behind the user, 'only x' followed after a babble-length pause by 'and y' is
    'only x and y', not 'only x' obeyed; 'only x' said alone is still obeyed, once the hold has run out."""
    split = np.concatenate([silence(0.5), words("only x", audio_dir), silence(0.6), words("and y", audio_dir),
                            silence(1.5)])
    rec = run_service(broker, client, counting, write_wav(audio_dir / "held.wav", split), TRANSLATING, BABBLE_RULES)
    assert [i.command for i in rec.of(Intent)] == [Command.axes_xy], [u.text for u in rec.of(Utterance)]
    alone = np.concatenate([silence(0.5), words("only x", audio_dir), silence(1.5)])
    rec = run_service(broker, client, counting, write_wav(audio_dir / "alone.wav", alone), TRANSLATING,
                      BABBLE_RULES)
    assert [i.command for i in rec.of(Intent)] == [Command.only_x], [u.text for u in rec.of(Utterance)]
    (unheld,) = [u for u in Endpointer(BABBLE_RULES).utterances(frames_of(alone)) if u.final]
    # recognised at the pause and (the pause's guess being no whole command: 'only y, z only, y' on one
    # machine, 'only y, y' on another) again where it would have ended; the end, babble_hold_ms later, used
    # that and was not recognised again
    held_in_vain = len(unheld.audio) + BABBLE_RULES.babble_hold_ms // BABBLE_RULES.frame_ms * 480
    assert len(counting.calls) <= 2 and held_in_vain not in counting.calls


def test_a_hold_is_decided_on_the_speech_alone_not_on_the_pauses_guess(broker, client, audio_dir):
    """The pause's guess of a command that may go on is not what the hold and its end use: misheard there
    ('only y, y'), 'only x' is still obeyed as 'only x'."""
    alone = np.concatenate([silence(0.5), words("only x", audio_dir), silence(1.5)])
    mishearing = MishearingPauses()
    rec = run_service(broker, client, mishearing, write_wav(audio_dir / "alone.wav", alone), TRANSLATING,
                      BABBLE_RULES)
    assert [i.command for i in rec.of(Intent)] == [Command.only_x], [u.text for u in rec.of(Utterance)]
    assert len(mishearing.calls) == 2, "recognised at the pause, and again where the babble rules would end it"
