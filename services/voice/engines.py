"""Speech recognisers behind one interface, chosen in config: faster-whisper (default) and pocketsphinx."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from services.voice.config import EngineConfig, EngineKind
from services.voice.models import ModelError, bundled_model
from shared.vocabulary import Vocabulary


class EngineError(RuntimeError):
    """The recogniser cannot start (missing model, bad model folder); the message says how to fix it."""


@dataclass(frozen=True)
class Transcript:
    text: str
    confidence: float  # 0-1, the engine's own
    no_speech: bool = False


class Recognizer(Protocol):
    name: str

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None) -> Transcript:
        """`expected`: the phrases that make sense now (the current state's commands), as a hint."""


def command_prompt(phrases: list[str], heading: str) -> str:
    return f"{heading}: " + ", ".join(phrases) + "."


def all_phrases(vocabulary: Vocabulary) -> list[str]:
    return [entry.phrases[0] for entry in vocabulary.commands.values()] + vocabulary.prompt_examples


class WhisperEngine:
    name = "whisper"

    def __init__(self, cfg: EngineConfig, vocabulary: Vocabulary):
        os.environ.setdefault("HF_HUB_OFFLINE", "1")  # never reach for a hub at run time
        from faster_whisper import WhisperModel

        self.language = cfg.language or vocabulary.language
        try:
            path = cfg.model_path or bundled_model(cfg.model, self.language)
        except ModelError as exc:
            raise EngineError(str(exc)) from None
        if not (path / "model.bin").is_file():
            raise EngineError(f"engine.model_path {path} is not a faster-whisper model folder (no model.bin)")
        try:
            self.model = WhisperModel(str(path), device="cpu", compute_type=cfg.compute_type,
                                      cpu_threads=cfg.cpu_threads)
        except (RuntimeError, ValueError, OSError) as exc:
            raise EngineError(f"cannot load the Whisper model {path}: {exc}") from None
        self.cfg = cfg
        self.heading = vocabulary.prompt_heading
        self.default_prompt = command_prompt(all_phrases(vocabulary), self.heading)

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None) -> Transcript:
        # measured: prompting with only the phrases valid now lifts accuracy (clean 83 → 90 %, 10 dB 69 → 76 %)
        prompt = command_prompt(expected, self.heading) if expected else self.default_prompt
        samples = audio.astype(np.float32) / 32768.0
        segments, _info = self.model.transcribe(
            samples, language=self.language, beam_size=self.cfg.beam_size, initial_prompt=prompt,
            condition_on_previous_text=False, without_timestamps=True, vad_filter=False, temperature=0.0)
        segments = list(segments)
        if not segments:
            return Transcript("", 0.0, no_speech=True)
        text = "".join(s.text for s in segments).strip()
        logprob = float(np.mean([s.avg_logprob for s in segments]))
        no_speech = max(s.no_speech_prob for s in segments) > self.cfg.no_speech_max
        return Transcript(text, math.exp(logprob), no_speech)


class PocketsphinxEngine:
    """A JSGF grammar of the commands. The grammar search has no rejection of its own (it turns chatter into
    commands), so every result is checked against a free decoding with the language model."""

    name = "pocketsphinx"

    def __init__(self, cfg: EngineConfig, vocabulary: Vocabulary):
        from pocketsphinx import Decoder

        if (cfg.language or vocabulary.language) != "en":
            raise EngineError(f"pocketsphinx has an English model only, the vocabulary is "
                              f"'{vocabulary.language}': use engine.kind: whisper")
        self.decoder = Decoder(lm=None)  # the bundled en-us acoustic model and dictionary
        for word, phones in cfg.pronunciations.items():
            self.decoder.add_word(word, phones, True)
        words = {w for e in vocabulary.commands.values() for p in e.phrases for w in p.split()}
        missing = sorted(w for w in words if not self.decoder.lookup_word(w) and not w.isdigit())
        phrases = sorted({p for e in vocabulary.commands.values() for p in e.phrases
                          if not any(w in missing for w in p.split())})
        numbers = " | ".join(sorted(vocabulary.numbers))
        grammar = ("#JSGF V1.0;\ngrammar commands;\n"
                   f"<number> = {numbers} [{numbers}];\n"
                   "<unit> = percent | millimeters;\n"
                   f"public <command> = {' | '.join(phrases)} | (set speed | speed | blend) <number> [<unit>]"
                   f" | {' | '.join(vocabulary.confirm.yes + vocabulary.confirm.no)};\n")
        self.decoder.add_jsgf_string("commands", grammar)
        from pocketsphinx import get_model_path

        self.decoder.add_lm_file("free", str(Path(get_model_path()) / "en-us" / "en-us.lm.bin"))
        self.unknown_words = missing

    def _decode(self, search: str, audio: np.ndarray) -> str:
        self.decoder.activate_search(search)
        self.decoder.start_utt()
        self.decoder.process_raw(audio.tobytes(), full_utt=True)
        self.decoder.end_utt()
        hyp = self.decoder.hyp()
        return "" if hyp is None else hyp.hypstr

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None) -> Transcript:
        commanded = self._decode("commands", audio)
        if not commanded:
            return Transcript("", 0.0, no_speech=True)
        free = set(re.findall(r"[a-z']+", self._decode("free", audio)))
        words = commanded.split()
        agreement = sum(w in free for w in words) / len(words)
        # measured: accepting partial agreement let 50 of 126 chatter and noise clips through; a command
        # counts only when the free decoding heard every one of its words
        return Transcript(commanded, agreement, no_speech=agreement < 1.0)


def make_recognizer(cfg: EngineConfig, vocabulary: Vocabulary) -> Recognizer:
    if cfg.kind is EngineKind.whisper:
        return WhisperEngine(cfg, vocabulary)
    return PocketsphinxEngine(cfg, vocabulary)
