"""Speech to intents for real: synthetic voices, Silero VAD and webrtcvad endpointing, the bundled Whisper
model, and the voice service as a process driving the FSM over the real broker."""

import os
import subprocess
import sys

import numpy as np
import pytest

from services.voice.audio import read_wav
from services.voice.config import EngineConfig, VadConfig, VadDetector
from services.voice.engines import WhisperEngine
from services.voice.nlu import Outcome, Understander
from services.voice.vad import Endpointer
from shared import topics
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from shared.messages import ErrorReport, FsmState, Intent, Utterance, UtteranceOutcome
from shared.vocabulary import load_vocabulary
from testbed.harness import bus_env
from testbed.voice.synth import RATE, write_wav
from tests.voice_support import spoken, stream


@pytest.fixture(scope="module")
def audio_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("voice")


@pytest.fixture(scope="module")
def whisper():
    return WhisperEngine(EngineConfig(), load_vocabulary())


# webrtcvad with the babble settings it was first tuned with; the default is Silero with its own
WEBRTC_BABBLE_VAD = VadConfig(detector=VadDetector.webrtc, start_above_noise_db=4.0, end_below_peak_db=10.0,
                              end_voiced_fraction=0.2)


def three_people_talking(audio_dir) -> list[np.ndarray]:
    """Three tuning voices, each saying the same four sentences from another one on."""
    from testbed.voice.synth import VOICES

    sentences = ["the delivery for hall two is late again today", "we should order more gloves before friday",
                 "did anyone see where the pallet jack went", "the coffee machine on the second floor is broken"]
    return [spoken(" ".join(sentences[k:] + sentences[:k]), audio_dir, voice=VOICES[k]) for k in range(3)]


def frames_of(samples):
    return (samples[i:i + 480] for i in range(0, len(samples) - 479, 480))


def test_endpointer_cuts_a_stream_into_utterances_with_preroll(audio_dir):
    path = stream(["take point", "begin", "end"], audio_dir, audio_dir / "three.wav", gap_s=1.0)
    samples = read_wav(path)
    utterances = list(Endpointer(VadConfig()).utterances(frames_of(samples), started_at=lambda: 1000.0))
    assert len(utterances) == 3
    first_voice = np.argmax(np.abs(samples) > 300) / RATE
    # the first utterance starts with the pre-roll: audio from before the first voiced frame
    assert len(utterances[0].audio) / RATE > 0.3 + 0.4 and first_voice > 0.3
    # when each was said, on the sample clock (the frames here are read far faster than real time)
    voiced = np.flatnonzero(np.convolve(np.abs(samples) > 300, np.ones(480), "same") > 0)
    onsets = voiced[np.r_[0, np.flatnonzero(np.diff(voiced) > RATE // 2) + 1]] / RATE
    assert len(onsets) == 3
    for utterance, onset in zip(utterances, onsets):
        assert abs(utterance.spoken_from - (1000.0 + onset)) < 0.15
        assert utterance.spoken_from + 0.2 < utterance.spoken_to


@pytest.mark.parametrize("text,voice,snr_db,command,slots", [
    ("take point", ("espeak", "en-us", 150), 10, Command.take_point, {}),
    ("begin", ("flite", "slt", 1.0), None, Command.begin, {}),
    ("set speed fifty percent", ("piper", "joe", 1.0), 10, Command.set_speed, {"value": 50.0, "unit": "percent"}),
    ("teleoperation mode", ("espeak", "en-gb", 175), None, Command.teleoperation_mode, {}),
])
def test_whisper_hears_commands_in_several_voices(audio_dir, whisper, text, voice, snr_db, command, slots):
    # accuracy over the whole vocabulary, voices and noise levels is measured in make bench-voice
    audio = spoken(text, audio_dir, voice=voice, snr_db=snr_db)
    transcript = whisper.transcribe(audio)
    understood = Understander(load_vocabulary(), 0.5).understand(transcript.text, transcript.confidence, None)
    assert (understood.outcome, understood.command, understood.slots) == (Outcome.intent, command, slots), transcript


class EncoderSpy:
    """The real CTranslate2 Whisper model, counting the mel frames each encoding reads."""

    def __init__(self, model):
        self.model, self.frames = model, []

    def __getattr__(self, name):
        return getattr(self.model, name)

    def encode(self, features, **kwargs):
        self.frames.append(features.shape[-1])
        return self.model.encode(features, **kwargs)


def test_whisper_encodes_the_utterance_and_a_little_silence_not_a_whole_window(audio_dir, whisper):
    # the rest of Whisper's 30 s window is silence's encoding, made once: a window cut short instead made
    # Whisper say "delete, delete, delete, ..." up to its token limit (delete is asked to be confirmed)
    audio = spoken("delete", audio_dir, voice=("espeak", "en-us", 150))
    spy = whisper.model.model = EncoderSpy(whisper.model.model)
    try:
        transcript = whisper.transcribe(audio)
    finally:
        whisper.model.model = spy.model
    speech_frames = len(audio) // 160
    assert len(spy.frames) == 1 and abs(spy.frames[0] - (speech_frames + 800)) <= 2, spy.frames
    # once or twice ("delete, delete": a repeated command is the command), not until the token limit
    assert transcript.text.lower().count("delete") <= 2, transcript
    understood = Understander(load_vocabulary(), 0.5).understand(transcript.text, transcript.confidence, None)
    assert (understood.outcome, understood.command) == (Outcome.confirm, Command.delete), transcript


def test_what_the_spliced_window_would_not_take_is_decided_on_the_whole_window(audio_dir, whisper):
    # a loop is a transcript longer than the audio can hold: with no room at all, every one is a loop
    audio = spoken("take point", audio_dir, voice=("espeak", "en-us", 150))
    spy = whisper.model.model = EncoderSpy(whisper.model.model)
    whisper.LOOP_TOKENS, whisper.LOOP_TOKENS_PER_S = 1, 0
    try:
        transcript = whisper.transcribe(audio)
        quiet = whisper.transcribe(np.zeros(16000, np.int16))  # a second of silence: no speech on either
        # a guess at a pause leaves it undecided (the recogniser cannot be stopped if speech goes on)
        guess = whisper.transcribe(audio, quick=True)
    finally:
        whisper.model.model = spy.model
        del whisper.LOOP_TOKENS, whisper.LOOP_TOKENS_PER_S
    assert spy.frames[1] == 3000 and spy.frames[3] == 3000 and len(spy.frames) == 5, spy.frames
    assert not guess.decided
    understood = Understander(load_vocabulary(), 0.5).understand(transcript.text, transcript.confidence, None)
    assert (understood.outcome, understood.command) == (Outcome.intent, Command.take_point), transcript
    assert quiet.no_speech or not quiet.text, quiet


class RecognitionSpy(EncoderSpy):
    """EncoderSpy that also keeps the no-speech probability of each decoding."""

    def __init__(self, model):
        super().__init__(model)
        self.no_speech = []

    def generate(self, *args, **kwargs):
        results = self.model.generate(*args, **kwargs)
        self.no_speech += [r.no_speech_prob for r in results]
        return results


def test_the_spliced_window_decides_up_to_its_own_no_speech_limit(audio_dir, whisper):
    """A short command ("stop" by a tuning voice) reads a higher no-speech probability on the spliced window
    than on the whole one: up to engine.spliced_no_speech_max it is heard there, above it the whole window
    decides (and hears the same "stop", 400-650 ms later on the tuning clips)."""
    from testbed.bench.voice import allowed_sets

    allowed = allowed_sets()["stop"]
    nlu = Understander(load_vocabulary(), 0.5)
    samples = spoken("stop", audio_dir, voice=("flite", "kal", 1.0))
    (utterance,) = Endpointer(VadConfig()).utterances(frames_of(samples))
    defaults = whisper.cfg

    def heard(**limits) -> RecognitionSpy:
        spy = whisper.model.model = RecognitionSpy(whisper.model.model)
        whisper.cfg = defaults.model_copy(update=limits)
        try:
            transcript = whisper.transcribe(utterance.audio, nlu.expected_phrases(allowed))
        finally:
            whisper.model.model, whisper.cfg = spy.model, defaults
        understood = nlu.understand(transcript.text, transcript.confidence, allowed)
        assert (understood.outcome, understood.command) == (Outcome.intent, Command.stop), transcript
        return spy

    spliced = heard()
    assert len(spliced.frames) == 1 and spliced.frames[0] < 3000, spliced.frames  # with the defaults
    no_speech = spliced.no_speech[0]  # about 0.6 for this clip: under spliced_no_speech_max (0.75)
    assert len(heard(spliced_no_speech_max=no_speech + 0.05).frames) == 1
    assert heard(spliced_no_speech_max=no_speech - 0.05).frames[-1] == 3000  # the whole window decided


@pytest.mark.parametrize("said,heard_before,command", [("only z", "but only z", Command.only_z),
                                                       ("y axis", "and y axis", Command.only_y)])
def test_what_whisper_transcribes_as_no_command_is_the_allowed_phrase_its_decoder_scores_close(
        audio_dir, whisper, said, heard_before, command):
    """Clean speech by a tuning voice (flite kal) that Whisper transcribes with a word too many: the decoder
    scores the state's phrases on the same audio and the said one comes out, nearly as likely: asked back."""
    from testbed.bench.voice import allowed_sets

    allowed = allowed_sets()[command.value]
    nlu = Understander(load_vocabulary(), 0.5)
    samples = spoken(said, audio_dir, voice=("flite", "kal", 1.0))
    (utterance,) = Endpointer(VadConfig()).utterances(frames_of(samples))
    transcript = whisper.transcribe(utterance.audio, nlu.expected_phrases(allowed))
    assert nlu.normalise(transcript.text) == heard_before, transcript
    assert nlu.understand(transcript.text, transcript.confidence, allowed).command is None, "no command as heard"
    understood = nlu.understand(transcript.text, transcript.confidence, allowed,
                                closest=lambda phrases: whisper.closest(transcript, phrases))
    assert (understood.outcome, understood.command) == (Outcome.confirm, command), transcript
    assert understood.reason.startswith(f"did you mean '{load_vocabulary().spoken(command)}'")


def voice_env(path, **extra):
    return {"NOCODE_AUDIO__KIND": "file", "NOCODE_AUDIO__PATH": str(path), **extra}


def test_spoken_session_drives_the_fsm_through_teaching(audio_dir, start_service, client):
    path = stream(["teaching mode", "take point", "begin spline", "end spline", "delete", "yes", "go home"], audio_dir,
                  audio_dir / "session" / "session.wav", gap_s=1.2)
    rec = client().watch(topics.FSM_STATE, "fsm").watch(topics.UTTERANCE, "voice").watch(topics.INTENT, "voice").start()
    start_service("fsm")
    start_service("voice", env=voice_env(path.parent))
    rec.wait_for(FsmState, lambda s: s.mode is Mode.idle and s.last_command is Command.home, timeout_s=90)
    intents = rec.of(Intent)
    # given when the words were spoken, before recognition published them; the sample clock keeps the gaps
    assert all(i.given_at < i.given_until < i.header.stamp for i in intents)
    assert all(b.given_at - a.given_at > 1.2 for a, b in zip(intents, intents[1:]))
    commands = [i.command for i in intents]
    assert commands == [Command.teaching_mode, Command.take_point, Command.begin, Command.end, Command.delete,
                        Command.home]
    visited = [(s.mode, s.sub_state) for s in rec.of(FsmState)]
    assert (Mode.teaching, "recording") in visited
    heard = rec.of(Utterance)
    assert [u.outcome for u in heard].count(UtteranceOutcome.confirm) == 1, "delete asked for a yes first"
    assert all(u.engine == "whisper" and u.latency_s < 5 for u in heard)


def test_chatter_noise_and_out_of_range_give_no_intent(audio_dir, start_service, client):
    folder = audio_dir / "nothing"
    stream(["the coffee machine on the second floor is broken again"], audio_dir, folder / "a_chatter.wav")
    rng = np.random.default_rng(3)
    write_wav(folder / "b_noise.wav", (rng.standard_normal(RATE * 4) * 2000).astype(np.int16))
    stream(["speed two hundred percent"], audio_dir, folder / "c_range.wav")
    stream(["take point"], audio_dir, folder / "d_other_mode.wav")
    rec = client().watch(topics.UTTERANCE, "voice").watch(topics.INTENT, "voice").start()
    start_service("fsm")
    rec.bus.publish(topics.INTENT, Intent(command=Command.playback_mode, source="keyboard"))
    start_service("voice", env=voice_env(folder, NOCODE_AUDIO__REAL_TIME="false"))
    refused = rec.wait_for(Utterance, lambda u: "allowed 1-100 percent" in u.reason, timeout_s=60)
    assert refused.outcome is UtteranceOutcome.rejected
    # refused in the words the user says, with what works here (not "'take_point' is not available now")
    other = rec.wait_for(Utterance, lambda u: u.command is Command.take_point, timeout_s=60)
    assert "'take point' is not available in playback mode (ready)" in other.reason
    assert "You can say: 'help', 'home', 'load program'" in other.reason and "take_point" not in other.reason
    assert not rec.of(Intent)
    assert all(u.outcome is UtteranceOutcome.rejected for u in rec.of(Utterance))


def test_malformed_audio_file_is_reported_and_skipped(audio_dir, start_service, client):
    folder = audio_dir / "mixed"
    folder.mkdir(exist_ok=True)
    (folder / "a_broken.wav").write_bytes(b"RIFF\x00\x00not a wave at all")
    stream(["teaching mode"], audio_dir, folder / "b_good.wav")
    rec = client().watch(topics.ERROR, "voice").watch(topics.INTENT, "voice").start()
    start_service("fsm")
    start_service("voice", env=voice_env(folder, NOCODE_AUDIO__REAL_TIME="false"))
    error = rec.wait_for(ErrorReport, timeout_s=30)
    assert "a_broken.wav" in error.reason and "not a readable WAV" in error.reason
    assert rec.wait_for(Intent, timeout_s=60).command is Command.teaching_mode


@pytest.mark.parametrize("env,message", [
    ({"NOCODE_AUDIO__KIND": "microphone", "NOCODE_AUDIO__DEVICE": "no-such-microphone"}, "microphone"),
    ({"NOCODE_AUDIO__KIND": "file", "NOCODE_AUDIO__PATH": "/nowhere/audio"}, "/nowhere/audio does not exist"),
    ({"NOCODE_ENGINE__MODEL_PATH": "/nowhere/model"}, "/nowhere/model is not a faster-whisper model folder"),
])
def test_missing_microphone_or_model_is_a_clear_start_up_error(broker, tmp_path, env, message):
    write_wav(tmp_path / "silence.wav", np.zeros(RATE, np.int16))  # an audio folder that is fine by itself
    base = voice_env(tmp_path)
    done = subprocess.run([sys.executable, "-m", "services.voice"], cwd=REPO_ROOT, capture_output=True, text=True,
                          timeout=60, env={**os.environ, **bus_env(broker.files), **base, **env})
    assert done.returncode == 2
    assert message in done.stderr


def test_babble_that_never_pauses_is_reported_too_noisy_and_the_next_command_still_heard(audio_dir):
    """Three voices talking at once for ~9 s: an endpointer waiting for a pause never ended it, and the user
    heard nothing back. It is cut at max_utterance_s and reported; a command after the babble is heard."""
    voices = three_people_talking(audio_dir)
    length = max(len(v) for v in voices)
    babble = sum(np.pad(v.astype(np.int32), (0, length - len(v)), mode="wrap") for v in voices)
    babble = np.clip(babble * 0.5, -32768, 32767).astype(np.int16)
    command = spoken("stop", audio_dir)
    samples = np.concatenate([np.zeros(RATE // 2, np.int16), babble, np.zeros(RATE, np.int16), command,
                              np.zeros(RATE, np.int16)])
    cfg = VadConfig()
    assert len(babble) / RATE > cfg.max_utterance_s + 1
    utterances = list(Endpointer(cfg).utterances(frames_of(samples)))
    assert utterances[0].too_long, "the babble is reported, not swallowed"
    assert not utterances[-1].too_long and len(utterances[-1].audio) / RATE < 2.0, "then 'stop' is heard"
    assert sum(u.too_long for u in utterances) <= 2, "reported once per stretch of noise, not every frame"


@pytest.mark.parametrize("cfg", [VadConfig(), WEBRTC_BABBLE_VAD], ids=["silero", "webrtc"])
def test_a_command_in_front_of_babble_ends_with_the_command_not_with_the_babble(audio_dir, cfg):
    """With the babble settings (vad.start_above_noise_db, end_below_peak_db, end_voiced_fraction; without
    them the babble starts an utterance before the command that runs on until cut as too long). Three
    people talk behind the user, 10 dB under the command, on and on, from 8 s before it (with Silero the
    settings apply once the babble has been heard: the first seconds of it are reported too noisy): the
    utterance ends within the hangover (plus a little) of the command's end, instead of running on with
    the babble until it is cut as too long, and the babble alone starts hardly anything."""
    voices = [v.astype(np.float64) for v in three_people_talking(audio_dir)]
    command = spoken("take point", audio_dir).astype(np.float64)
    lead, length = 8 * RATE, 16 * RATE
    babble = sum(np.resize(v, length) for v in voices)
    level = np.sqrt(np.mean(command[np.abs(command) > 0.02 * np.abs(command).max()] ** 2))
    samples = babble * level / np.sqrt(np.mean(babble ** 2)) / 10 ** (10 / 20)
    samples[lead:lead + len(command)] += command
    loud = np.nonzero(np.abs(command) > 0.02 * np.abs(command).max())[0]
    said_to = (lead + loud[-1]) / RATE
    without = cfg.model_copy(update={"start_above_noise_db": None, "end_below_peak_db": None,
                                     "end_voiced_fraction": 0.0})
    babbled = np.clip(samples, -32768, 32767).astype(np.int16)
    assert not [u for u in Endpointer(without).utterances(frames_of(babbled))
                if u.spoken_from <= said_to <= u.spoken_to and not u.too_long], "the settings are what does it"
    utterances = list(Endpointer(cfg).utterances(frames_of(np.clip(samples, -32768, 32767).astype(np.int16))))
    heard = [u for u in utterances if u.spoken_from <= said_to <= u.spoken_to + cfg.hangover_ms / 1000]
    assert len(heard) == 1 and not heard[0].too_long, utterances
    assert heard[0].spoken_to - said_to < 0.5, f"ended {heard[0].spoken_to - said_to:.2f} s after the command"
    assert len(utterances) <= 4, [(u.spoken_from, u.spoken_to, u.too_long) for u in utterances]


def test_commands_said_in_quick_succession_in_a_quiet_room_are_each_heard(audio_dir):
    """With the babble settings too, the bar to start an utterance follows the median energy of the last
    ~3 s: the user's own commands, 0.45 s apart, do not raise it so far that the next one is missed."""
    texts = ["take point", "stop", "take point", "go home", "take point", "stop"]
    gap = np.zeros(int(0.45 * RATE), np.int16)
    samples = np.concatenate([np.zeros(RATE // 2, np.int16)] + [p for t in texts for p in (spoken(t, audio_dir), gap)])
    for cfg in (VadConfig(), WEBRTC_BABBLE_VAD):
        utterances = [u for u in Endpointer(cfg).utterances(frames_of(samples)) if not u.too_long]
        assert len(utterances) == len(texts), [(u.spoken_from, u.spoken_to) for u in utterances]


def _in_noise(command: np.ndarray, kind: str, snr_db: float, lead_s: float,
              seed: int = 3) -> tuple[np.ndarray, float, float]:
    """The command (a clip with its own silence around it) after lead_s of a noise that goes on, snr_db under
    it; and when its sound starts and ends (s)."""
    from testbed.voice.synth import noise

    command = command.astype(np.float64)
    loud = np.nonzero(np.abs(command) > 0.02 * np.abs(command).max())[0]
    level = np.sqrt(np.mean(command[loud[0]:loud[-1]] ** 2))
    lead = int(lead_s * RATE)
    samples = noise(kind, lead_s + len(command) / RATE + 1.5, seed) * level / 10 ** (snr_db / 20)
    samples[lead:lead + len(command)] += command
    return np.clip(samples, -32768, 32767).astype(np.int16), (lead + loud[0]) / RATE, (lead + loud[-1]) / RATE


@pytest.mark.parametrize("kind", ["whitenoise", "machine"])
def test_silero_hears_a_short_command_in_steady_noise_and_nothing_in_the_noise_alone(audio_dir, kind):
    """The default detector (Silero VAD): 'stop' 10 dB over white noise or a machine's hum and strikes, after
    8 s of that noise, is one utterance that holds all of it; the noise alone starts none. webrtcvad with
    its noise floor, the default before, starts utterances in this machine noise."""
    cfg = VadConfig()
    assert cfg.detector is VadDetector.silero
    samples, said_from, said_to = _in_noise(spoken("stop", audio_dir), kind, 10.0, lead_s=8.0)
    utterances = list(Endpointer(cfg).utterances(frames_of(samples)))
    assert len(utterances) == 1 and not utterances[0].too_long, [(u.spoken_from, u.spoken_to) for u in utterances]
    u = utterances[0]
    # Silero takes a few windows to be sure (measured: 0.13 s into the 's'); the pre-roll holds what came before
    assert said_from - 0.05 < u.spoken_from < said_from + cfg.preroll_ms / 1000 - 0.1, (said_from, u.spoken_from)
    # its last voiced frame may be before the quiet 'p'; the audio goes on for the hangover after it
    assert said_to - 0.15 < u.spoken_to < said_to + 0.3, (said_to, u.spoken_to)
    assert len(u.audio) / RATE > said_to - said_from + cfg.hangover_ms / 1000
    alone = samples[:int(7.5 * RATE)]
    assert not list(Endpointer(cfg).utterances(frames_of(alone)))
    if kind == "machine":
        before = VadConfig(detector=VadDetector.webrtc, start_above_noise_db=None, end_below_peak_db=None,
                           end_voiced_fraction=0.0)
        assert list(Endpointer(before).utterances(frames_of(alone)))


def test_the_babble_rules_apply_only_while_people_talk_behind_the_user(audio_dir):
    """With Silero the babble settings apply once most of the last ~5 s was speech: in a quiet room or steady
    noise they are off (they cut commands at weak syllables there), behind talking people they are on."""
    voices = [v.astype(np.float64) for v in three_people_talking(audio_dir)]
    babble = sum(np.resize(v, 8 * RATE) for v in voices)
    babble = (babble * 1000 / np.sqrt(np.mean(babble ** 2))).astype(np.int16)
    white, _, _ = _in_noise(spoken("stop", audio_dir), "whitenoise", 10.0, lead_s=8.0)
    for samples, behind in ((babble, True), (white[:8 * RATE], False)):
        endpointer = Endpointer(VadConfig())
        list(endpointer.utterances(frames_of(samples)))
        assert endpointer.babble_behind() is behind
