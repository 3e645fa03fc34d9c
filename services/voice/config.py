"""Settings of the voice service (config/voice.yaml; NOCODE_<FIELD> overrides, nested with __)."""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field, model_validator

from services.voice.models import WhisperModelName
from shared.config import RepoPath, ServiceSettings


class AudioKind(StrEnum):
    microphone = "microphone"
    file = "file"  # a WAV file, or a folder of them, played as a stream
    pipe = "pipe"  # raw 16-bit mono PCM from a named pipe, at the writer's pace (arecord, a network receiver)


class AudioConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: AudioKind = AudioKind.microphone
    device: str | int | None = Field(None, description="Microphone: sounddevice name or index (None = default).")
    path: RepoPath | None = Field(None, description=(
        "File source: a .wav file or a folder of .wav files. Pipe source: the named pipe (FIFO) to read."))
    real_time: bool = Field(True, description="File source: deliver audio at the pace a microphone would.")
    loop: bool = Field(False, description="File source: start again at the end (a demo's endless speaker).")
    sample_rate: int = Field(16000, description="Recognisers take 16 kHz mono.")

    @model_validator(mode="after")
    def _file_needs_path(self):
        if self.kind in (AudioKind.file, AudioKind.pipe) and self.path is None:
            raise ValueError(f"audio.path is required for a {self.kind.value} source")
        return self


class VadDetector(StrEnum):
    silero = "silero"  # Silero VAD (faster-whisper's ONNX model)
    webrtc = "webrtc"  # webrtcvad with a noise floor, and the babble settings below


class VadConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    detector: VadDetector = Field(VadDetector.silero, description=(
        "What decides speech or not, frame by frame. Silero, on the tuning voices with 10 s of the noise heard "
        "first: commands cut right at 10 dB white noise 0.99 → 1.0, babble 0.04 → 0.81, utterances started "
        "by babble or machine noise alone 1.8 → 0.1 a clip."))
    silero_threshold: float = Field(0.5, gt=0, lt=1, description=(
        "Silero: a frame is speech from this probability on (0.15 less inside an utterance)."))
    babble_when_heard: bool = Field(True, description=(
        "Silero: the three babble settings below apply only while most of the last ~5 s was speech (people "
        "talking behind the user), so that in quiet or steady noise they cut no command at a weak syllable. "
        "webrtcvad cannot tell babble from the user: with it they always apply when set."))
    aggressiveness: int = Field(2, ge=0, le=3, description="webrtcvad: 3 is the most eager to call audio noise.")
    frame_ms: int = Field(30, description="10, 20 or 30 ms frames.")
    preroll_ms: int = Field(300, ge=0, description="Audio kept from before speech starts (first syllables).")
    start_ms: int = Field(90, ge=10, description="Voiced audio needed to start an utterance.")
    hangover_ms: int = Field(400, ge=30, description="Silence that ends an utterance.")
    speculate_ms: int = Field(90, ge=0, description=(
        "Silence after which the speech so far is already recognised, so that the answer is ready when the "
        "hangover has confirmed the end (speech going on discards it); 0: recognise only after the hangover."))
    early_end_ms: int = Field(250, ge=0, description=(
        "Silence after which an utterance ends before the hangover when the speech so far, as recognised at "
        "its pause, is a whole command said exactly (its unit said) that no other command allowed now goes "
        "on from ('only x' waits: 'only x and y' may follow; a program's name too); never while the babble "
        "rules apply (people talking behind the user: always with webrtcvad); 0: always the hangover. On the "
        "tuning clips a 250 ms hangover split none of 520 commands, 200 ms one."))
    babble_hold_ms: int = Field(600, ge=0, description=(
        "While the babble rules apply, an utterance whose speech so far is a command another allowed one goes "
        "on from ('only x': 'only x and z') is held open this much longer where it would end: the babble's "
        "pauses and the rule that ends speech below its peak cut 'only x and z' into 'only x', which was "
        "obeyed. Held, it is taken only as its first clauses said exactly (the babble heard in the hold is "
        "written after them). 0: off."))
    min_speech_ms: int = Field(100, ge=0, description=(
        "Shorter bursts are noise. 200 dropped 'stop', 'no' and 'end' in noise (6 of 7 'stop's at 10 dB white)."))
    max_utterance_s: float = Field(6.0, gt=0, description="Commands are short: longer speech is chatter.")
    # the babble settings: on the tuning voices, with Silero and babble_when_heard, 6 / 8 / 0.2 cut 81 % of
    # commands in 10 dB babble right (4 / 10 / 0.2: 54 %, 8 / 8: 78 %, 10 / 8: 64 %, 6 / 6: 74 %)
    start_above_noise_db: float | None = Field(6.0, gt=0, le=30, description=(
        "An utterance starts only on frames this far above the noise's median energy over the last ~3 s: "
        "babble, which is speech, starts none. None: off."))
    end_below_peak_db: float | None = Field(8.0, gt=0, le=40, description=(
        "Within an utterance a frame this far below the utterance's recent peak counts as silence: speech in "
        "front of babble ends although the babble behind it goes on. None: off."))
    end_voiced_fraction: float = Field(0.2, ge=0, lt=1, description=(
        "An utterance ends when at most this fraction of the last hangover_ms was voiced (0: only when all of "
        "it was silent): stray loud frames of babble behind the speech do not hold the utterance open. With "
        "webrtcvad, where they always apply, the three (4 dB, 10 dB, 0.2) measured on the tuning voices: "
        "10 dB babble 25 % → 44 % of commands right, but 10 dB white 73.5 % → 71.5 %, 5 dB steady noise "
        "72 % → 65 % and wrong commands 0.4 % → 0.9 %: there, for a cell where people talk only."))
    push_to_talk: bool = Field(False, description="Listen only while the GUI/keyboard holds the talk button.")

    @model_validator(mode="after")
    def _early_end_between_pause_and_hangover(self):
        if self.early_end_ms and not 0 < self.speculate_ms < self.early_end_ms < self.hangover_ms:
            raise ValueError(f"vad.early_end_ms ({self.early_end_ms}) needs the pause's recognition "
                             f"(speculate_ms {self.speculate_ms}) before it and the hangover "
                             f"({self.hangover_ms}) after it; 0 turns it off")
        return self


class EngineKind(StrEnum):
    whisper = "whisper"
    pocketsphinx = "pocketsphinx"


class EncoderWindow(StrEnum):
    auto = "auto"
    spliced = "spliced"
    whole = "whole"


class EngineConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: EngineKind = EngineKind.whisper
    model: WhisperModelName = Field(WhisperModelName.auto, description=(
        "The bundled Whisper model (services/voice/models.py): tiny.en (English), base (multilingual), or "
        "auto: tiny.en for an English vocabulary, base for another language."))
    model_path: RepoPath | None = Field(None, description="A faster-whisper model folder instead of a bundled one.")
    compute_type: str = "int8"
    cpu_threads: int = Field(2, ge=1, le=16)
    beam_size: int = Field(1, ge=1, le=10)
    language: str | None = Field(None, description="What Whisper listens for; None: the vocabulary's language.")
    no_speech_max: float = Field(0.6, ge=0, le=1, description="Whisper's no-speech probability above which "
                                                              "an utterance is noise.")
    spliced_no_speech_max: float = Field(0.75, ge=0, le=1, description=(
        "spliced: the no-speech probability above which the whole window decides. A short command reads higher "
        "on the spliced window than on the whole one (tuning voices: 'stop', 'switch', 'end', 'lock on', 'go "
        "home' at 0.60-0.72, each heard the same on the whole window, 400-650 ms later; chatter at 0.91)."))
    window: EncoderWindow = Field(EncoderWindow.auto, description=(
        "Whisper reads 30 s windows. spliced: its encoder reads the utterance and encoder_silence_s of silence "
        "after it, and the rest of the window is silence's encoding, made once; what that would not take (a "
        "loop, no speech) is decided on the whole window. Measured on the tuning voices (tiny.en, 240 "
        "utterances): recognition 630 -> 210 ms p50, right commands 212 -> 216; base in German: 22 -> 3 of "
        "40 right. whole: all 30 s each time. auto: spliced for the bundled tiny.en, whole for other models."))
    encoder_silence_s: float = Field(8.0, ge=0.2, le=25, description=(
        "spliced: the silence encoded with the utterance, the first half of which keeps that encoding "
        "(tuning voices: 4 s 176 ms p50 and 6 of 240 decoded again, 8 s 213 ms and 2, 12 s 254 ms and 2)."))
    pronunciations: dict[str, str] = Field(
        default_factory=lambda: {"teleoperation": "T EH L AH AA P ER EY SH AH N"},
        description="pocketsphinx: words its dictionary lacks, in CMU phones.")


class VoiceSettings(ServiceSettings):
    service = "voice"

    audio: AudioConfig = Field(default_factory=AudioConfig)
    vad: VadConfig = Field(default_factory=VadConfig)
    engine: EngineConfig = Field(default_factory=EngineConfig)
    min_confidence: float = Field(0.5, ge=0, le=1, description="Less sure than this: ask the user to repeat. "
                                  "Confidence = phrase match x (0.5 + 0.5 x recogniser confidence).")
    confirm_timeout_s: float = Field(6.0, gt=0, description="How long a yes/no question waits for its answer.")
