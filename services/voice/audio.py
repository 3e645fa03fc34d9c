"""Audio sources behind one interface: 16 kHz mono int16 frames from a microphone or from WAV files."""

from __future__ import annotations

import time
import wave
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

import numpy as np

from services.voice.config import AudioConfig, AudioKind


class AudioError(RuntimeError):
    """The audio source cannot be used; the message says which and why."""


class AudioSource(Protocol):
    description: str
    started_at: float  # UNIX s of the first sample: frame k was heard at started_at + k * frame_ms

    def frames(self, frame_ms: int) -> Iterator[np.ndarray]:
        """int16 frames of frame_ms each, until the source ends; consecutive (a sample clock)."""


def read_wav(path: Path, sample_rate: int = 16000) -> np.ndarray:
    try:
        with wave.open(str(path), "rb") as w:
            if w.getsampwidth() != 2 or w.getnchannels() != 1 or w.getframerate() != sample_rate:
                raise AudioError(f"{path}: need 16-bit mono {sample_rate} Hz WAV, got {8 * w.getsampwidth()}-bit "
                                 f"{w.getnchannels()} channel(s) at {w.getframerate()} Hz")
            return np.frombuffer(w.readframes(w.getnframes()), np.int16)
    except (wave.Error, EOFError, OSError) as exc:
        raise AudioError(f"{path}: not a readable WAV file ({exc})") from None


class WavSource:
    """A WAV file or a folder of them (in name order), as one stream, optionally at real-time pace.
    A malformed file in a folder is reported and skipped; the stream goes on."""

    def __init__(self, path: Path, sample_rate: int = 16000, real_time: bool = True, on_error=None,
                 loop: bool = False):
        if not path.exists():
            raise AudioError(f"audio file or folder {path} does not exist")
        self.files = sorted(path.glob("*.wav")) if path.is_dir() else [path]
        if not self.files:
            raise AudioError(f"no .wav files in {path}")
        self.sample_rate, self.real_time, self.on_error, self.loop = sample_rate, real_time, on_error, loop
        self.description = f"audio from {path}"
        self.started_at = 0.0

    def frames(self, frame_ms: int) -> Iterator[np.ndarray]:
        n = self.sample_rate * frame_ms // 1000
        started, sent = time.monotonic(), 0
        self.started_at = time.time()
        while True:
            for samples in self._files():
                for i in range(0, len(samples) - n + 1, n):
                    if self.real_time:  # a microphone's pace
                        delay = started + sent * frame_ms / 1000 - time.monotonic()
                        if delay > 0:
                            time.sleep(delay)
                    sent += 1
                    yield samples[i:i + n]
            if not self.loop:
                return

    def _files(self) -> Iterator[np.ndarray]:
        for path in self.files:
            try:
                yield read_wav(path, self.sample_rate)
            except AudioError as exc:
                if self.on_error is None or len(self.files) == 1:
                    raise
                self.on_error(str(exc))


class PipeSource:
    """Raw little-endian int16 mono samples from a named pipe, e.g. `arecord -t raw -f S16_LE -r 16000 -c 1 >
    FIFO` or a network audio receiver. The writer sets the pace, as a microphone does; the stream ends when the
    writer closes the pipe."""

    def __init__(self, path: Path, sample_rate: int = 16000):
        if not path.is_fifo():
            raise AudioError(f"{path} is not a named pipe (make one with: mkfifo {path})")
        self.path, self.sample_rate = path, sample_rate
        self.description = f"audio from pipe {path}"
        self.started_at = 0.0

    def frames(self, frame_ms: int) -> Iterator[np.ndarray]:
        size = 2 * (self.sample_rate * frame_ms // 1000)
        with open(self.path, "rb") as pipe:  # blocks until a writer opens it
            first = True
            while len(data := pipe.read(size)) == size:  # a short read is the writer closing: read() waits
                if first:  # the samples were heard during the frame before the read returned
                    self.started_at, first = time.time() - frame_ms / 1000, False
                yield np.frombuffer(data, "<i2").astype(np.int16)


class MicrophoneSource:
    def __init__(self, device, sample_rate: int = 16000):
        try:
            import sounddevice as sd
        except OSError as exc:  # PortAudio missing
            raise AudioError(f"no audio system for a microphone: {exc}") from None
        try:
            sd.check_input_settings(device=device, channels=1, dtype="int16", samplerate=sample_rate)
        except (ValueError, sd.PortAudioError) as exc:
            raise AudioError(f"microphone {device if device is not None else '(default)'} not usable: {exc}") from None
        self.sd, self.device, self.sample_rate = sd, device, sample_rate
        self.description = f"microphone {device if device is not None else '(default)'}"
        self.started_at = 0.0

    def frames(self, frame_ms: int) -> Iterator[np.ndarray]:
        n = self.sample_rate * frame_ms // 1000
        with self.sd.InputStream(device=self.device, channels=1, dtype="int16", samplerate=self.sample_rate,
                                 blocksize=n) as stream:
            self.started_at = time.time()  # the blocking reads queue the samples heard meanwhile
            while True:
                data, _overflowed = stream.read(n)
                yield data[:, 0].copy()


def open_source(cfg: AudioConfig, on_error=None) -> AudioSource:
    if cfg.kind is AudioKind.microphone:
        return MicrophoneSource(cfg.device, cfg.sample_rate)
    if cfg.kind is AudioKind.pipe:
        return PipeSource(cfg.path, cfg.sample_rate)
    return WavSource(cfg.path, cfg.sample_rate, cfg.real_time, on_error, cfg.loop)
