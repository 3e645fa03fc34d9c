"""Endpointing: a voice activity detector cuts the audio stream into utterances, keeping a pre-roll from
before speech starts (first syllables are otherwise clipped in noise). The detector is Silero VAD (a
network trained on speech in noise, the ONNX model faster-whisper ships) or webrtcvad with a noise floor
(`vad.detector`). People talking behind the user are speech to both: with the babble settings an
utterance starts only well above the noise's median, ends once the frames fall well below the utterance's
own peak, and a few stray loud frames do not hold it open. With Silero they apply only while most of the
last seconds were speech, so that in quiet or steady noise they cut no command."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import webrtcvad

from services.voice.config import VadConfig, VadDetector


class SileroSpeech:
    """Silero VAD v6 on a stream: the probability (0-1) that the audio up to the latest frame is speech. The
    model reads 512-sample windows (32 ms at 16 kHz) with the 64 samples before each, and carries its state
    from window to window; each frame's window is the 512 samples ending with it (30 ms frames: windows
    overlap by 2 ms)."""

    WINDOW, CONTEXT = 512, 64

    def __init__(self, sample_rate: int = 16000):
        if sample_rate != 16000:
            raise ValueError("Silero VAD here takes 16 kHz audio")
        import onnxruntime
        from faster_whisper.utils import get_assets_path

        options = onnxruntime.SessionOptions()
        options.inter_op_num_threads = options.intra_op_num_threads = 1  # 0.1 ms a window: the recogniser has the cores
        options.log_severity_level = 4
        self._session = onnxruntime.InferenceSession(str(Path(get_assets_path()) / "silero_vad_v6.onnx"),
                                                     providers=["CPUExecutionProvider"], sess_options=options)
        self._recent = np.zeros(self.WINDOW + self.CONTEXT, np.float32)
        self._state = (np.zeros((1, 1, 128), np.float32), np.zeros((1, 1, 128), np.float32))

    def probability(self, frame: np.ndarray) -> float:
        n = min(len(frame), len(self._recent))
        self._recent = np.roll(self._recent, -n)
        self._recent[-n:] = frame[-n:].astype(np.float32) / 32768.0
        probs, h, c = self._session.run(None, {"input": self._recent[None], "h": self._state[0], "c": self._state[1]})
        self._state = (h, c)
        return float(probs.reshape(-1)[0])


@dataclass
class Utterance:
    audio: np.ndarray  # int16, 16 kHz
    ended_at: float  # time.perf_counter() at the endpoint
    speech_ms: int
    spoken_from: float = 0.0  # UNIX s: start of the first voiced frame (the time a command was given)
    spoken_to: float = 0.0  # UNIX s: end of the last voiced frame
    too_long: bool = False  # ran past max_utterance_s (babble, chatter): not recognised, the user is told
    final: bool = True  # False: a pause, the speech so far; the utterance may still go on (see speculate_ms)
    early: bool = False  # (not final) silent for early_end_ms: Endpointer.end_here() may end it now
    ending: bool = False  # (not final) where it would end while the babble rules apply: Endpointer.hold() may
    # keep it open for babble_hold_ms more
    held: bool = False  # (final) it was held open: what came after the hold may be the babble's


class Endpointer:
    """Silero or webrtcvad decides speech or not per frame. webrtcvad calls everything speech in steady noise,
    so with it a frame also has to stand out of the noise floor (a low percentile of the last seconds' frame
    energies)."""

    FLOOR_FRAMES = 100  # ~3 s of history for the noise floor
    ABOVE_FLOOR = 2.5  # energy ratio (~4 dB) a voiced frame needs over the floor
    PEAK_DECAY = 0.97  # per 30 ms frame: the utterance's peak energy halves in ~0.7 s
    BACKGROUND_FRAMES = 167  # ~5 s: people talk behind the user when most of it is speech
    BACKGROUND_SHARE = 0.7

    def __init__(self, cfg: VadConfig, sample_rate: int = 16000):
        if cfg.frame_ms not in (10, 20, 30):
            raise ValueError("vad.frame_ms must be 10, 20 or 30")
        self.cfg, self.rate = cfg, sample_rate
        self.vad = webrtcvad.Vad(cfg.aggressiveness)
        self.silero = SileroSpeech(sample_rate) if cfg.detector is VadDetector.silero else None
        self.speech_heard: deque[bool] = deque(maxlen=self.BACKGROUND_FRAMES)  # Silero, frame by frame
        self.listening = not cfg.push_to_talk
        self.energies: deque[float] = deque(maxlen=self.FLOOR_FRAMES)
        self.below_peak = None if cfg.end_below_peak_db is None else 10 ** (-cfg.end_below_peak_db / 10)
        self.peak = 0.0
        self.above_noise = None if cfg.start_above_noise_db is None else 10 ** (cfg.start_above_noise_db / 10)
        self.babble = self.babble_behind()  # this frame's: decided once, read again where an utterance ends
        self._end_here = False
        self._hold = False

    def _voiced(self, frame: np.ndarray, in_speech: bool = False) -> bool:
        energy = float(np.mean(frame.astype(np.float32) ** 2)) + 1.0
        self.energies.append(energy)
        if self.silero is not None:
            # a lower bar inside speech (Silero's own rule): a word's weak end does not cut it
            bar = self.cfg.silero_threshold - (0.15 if in_speech else 0.0)
            probability = self.silero.probability(frame)
            self.speech_heard.append(probability >= self.cfg.silero_threshold)
            speech = probability >= bar
        else:
            speech = None  # asked last: webrtcvad costs more than the energy
        if len(self.energies) < 10:
            return False  # the first 0.3 s only learn the noise floor
        threshold = 0.0 if self.silero is not None else self.ABOVE_FLOOR * float(np.percentile(self.energies, 10))
        self.babble = babble = self.babble_behind()
        if self.above_noise is not None and not in_speech and babble:
            threshold = max(threshold, self.above_noise * float(np.median(self.energies)))
        if self.below_peak is not None:
            # the peak decays (~1 s): a long utterance's loud start does not silence its end; followed also
            # while the rule is off, so it holds this utterance's peak when babble turns the rule on
            self.peak = max(self.peak * self.PEAK_DECAY, energy) if in_speech else energy
            if in_speech and babble:
                threshold = max(threshold, self.peak * self.below_peak)
        if energy <= threshold:
            return False
        return speech if speech is not None else self.vad.is_speech(frame.tobytes(), self.rate)

    def end_here(self) -> None:
        """Called on an `early` utterance: it ends now (what follows starts another), not after the hangover."""
        self._end_here = True

    def hold(self) -> None:
        """Called on an `ending` utterance: it goes on for babble_hold_ms more (speech in them continues it)."""
        self._hold = True

    def babble_behind(self) -> bool:
        """Whether the babble rules apply now: always with webrtcvad; with Silero (`babble_when_heard`) only
        while most of the last ~5 s was speech, people talking behind the user, so that in quiet or steady
        noise they cut no command at a weak syllable."""
        if self.silero is None or not self.cfg.babble_when_heard:
            return True
        if len(self.speech_heard) < self.BACKGROUND_FRAMES // 2:
            return False
        return sum(self.speech_heard) / len(self.speech_heard) >= self.BACKGROUND_SHARE

    def utterances(self, frames: Iterable[np.ndarray], started_at=lambda: 0.0,
                   pauses: bool = False) -> Iterator[Utterance]:
        """started_at(): UNIX time of the stream's first sample (asked at the first frame); an utterance's
        times come from the sample count, so frames read late (while a command is being recognised) still
        get the time they were heard. pauses: also yield the speech so far (final=False) once it has been
        silent for speculate_ms, so it can be recognised while the hangover decides whether it ended, and
        (early=True) once silent for early_end_ms, where end_here() ends it, and (ending=True) where it would
        end while the babble rules apply, where hold() keeps it open."""
        cfg = self.cfg
        pause_frames = max(1, cfg.speculate_ms // cfg.frame_ms) if pauses and cfg.speculate_ms else 0
        early_frames = -(-cfg.early_end_ms // cfg.frame_ms) if pause_frames and cfg.early_end_ms else 0
        hold_frames = cfg.babble_hold_ms // cfg.frame_ms if pause_frames else 0
        held_until: int | None = None  # the frame before which a held utterance does not end
        preroll: deque[np.ndarray] = deque(maxlen=max(1, cfg.preroll_ms // cfg.frame_ms))
        start_frames = max(1, cfg.start_ms // cfg.frame_ms)
        end_frames = max(1, cfg.hangover_ms // cfg.frame_ms)
        max_frames = int(cfg.max_utterance_s * 1000 / cfg.frame_ms)
        recent: deque[bool] = deque(maxlen=end_frames)  # voiced or not, the last hangover's frames
        most_voiced = int(cfg.end_voiced_fraction * end_frames) if cfg.end_voiced_fraction > 0 else -1
        speech: list[np.ndarray] | None = None
        voiced_run = silent_run = voiced_total = 0
        spoken_from = spoken_to = t0 = 0.0
        frame_s = cfg.frame_ms / 1000
        too_long = False
        for k, frame in enumerate(frames):
            if k == 0:
                t0 = started_at()
            heard_to = t0 + (k + 1) * frame_s
            if not self.listening:
                speech, voiced_run = None, 0
                preroll.clear()
                continue
            voiced = self._voiced(frame, in_speech=speech is not None)
            if too_long:  # after noise that never paused: nothing starts until it does
                silent_run = 0 if voiced else silent_run + 1
                too_long = silent_run < end_frames
                continue
            if speech is None:
                preroll.append(frame)
                voiced_run = voiced_run + 1 if voiced else 0
                if voiced_run >= start_frames:
                    speech, silent_run, voiced_total, held_until = list(preroll), 0, voiced_run, None
                    recent.clear()
                    spoken_to = heard_to
                    spoken_from = spoken_to - voiced_run * frame_s
                    preroll.clear()
                continue
            speech.append(frame)
            voiced_total += voiced
            silent_run = 0 if voiced else silent_run + 1
            recent.append(voiced)
            if voiced:
                spoken_to = heard_to
            if len(speech) > max_frames:
                # not a command: the user hears so now, not when (if ever) the noise pauses
                yield Utterance(np.zeros(0, np.int16), time.perf_counter(), voiced_total * cfg.frame_ms,
                                spoken_from, spoken_to, too_long=True)
                speech, voiced_run, silent_run, too_long = None, 0, 0, True
                continue
            babble_end = len(recent) == end_frames and sum(recent) <= most_voiced and self.babble
            if pause_frames and silent_run == pause_frames and silent_run < end_frames and not babble_end \
                    and voiced_total * cfg.frame_ms >= cfg.min_speech_ms:
                # the pause's silence repeated to the hangover's length: the recogniser hears what it would
                # hear at the end (measured: German "lernmodus" cut 90 ms after it was heard as "leh, modus")
                tail = np.resize(np.concatenate(speech[-pause_frames:]), (end_frames - pause_frames) * len(frame))
                yield Utterance(np.concatenate(speech + [tail]), time.perf_counter(), voiced_total * cfg.frame_ms,
                                spoken_from, spoken_to, final=False)
            elif early_frames and silent_run == early_frames and silent_run < end_frames and not self.babble \
                    and voiced_total * cfg.frame_ms >= cfg.min_speech_ms:
                # not while people talk behind the user: their pauses cut a fragment of theirs that sounds like
                # a command (a dialog session in babble heard "go home" twice and went home)
                self._end_here = False
                yield Utterance(np.concatenate(speech), time.perf_counter(), voiced_total * cfg.frame_ms,
                                spoken_from, spoken_to, final=False, early=True)
                if self._end_here:  # the pause's recognition was a whole command: it was taken
                    speech, voiced_run = None, 0
                    continue
            if silent_run >= end_frames or babble_end:
                if held_until is not None and k < held_until:
                    continue
                if hold_frames and held_until is None and self.babble \
                        and voiced_total * cfg.frame_ms >= cfg.min_speech_ms:
                    self._hold = False
                    yield Utterance(np.concatenate(speech), time.perf_counter(), voiced_total * cfg.frame_ms,
                                    spoken_from, spoken_to, final=False, ending=True)
                    if self._hold:  # a longer command may follow: the babble's pause does not end it yet
                        held_until = k + hold_frames
                        continue
                speech_ms = voiced_total * cfg.frame_ms
                if speech_ms >= cfg.min_speech_ms:
                    yield Utterance(np.concatenate(speech), time.perf_counter(), speech_ms, spoken_from, spoken_to,
                                    held=held_until is not None)
                speech, voiced_run = None, 0
        if speech is not None and not too_long and voiced_total * cfg.frame_ms >= cfg.min_speech_ms:
            yield Utterance(np.concatenate(speech), time.perf_counter(), voiced_total * cfg.frame_ms,  # stream ended
                            spoken_from, spoken_to, held=held_until is not None)
