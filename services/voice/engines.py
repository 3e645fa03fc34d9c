"""Speech recognisers behind one interface, chosen in config: faster-whisper (default) and pocketsphinx."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from services.voice.config import EncoderWindow, EngineConfig, EngineKind
from services.voice.models import ModelError, WhisperModelName, bundled_model, resolved
from shared.vocabulary import Vocabulary


class EngineError(RuntimeError):
    """The recogniser cannot start (missing model, bad model folder); the message says how to fix it."""


@dataclass(frozen=True)
class Transcript:
    text: str
    confidence: float  # 0-1, the engine's own
    no_speech: bool = False
    decided: bool = True  # False: a quick guess left it to the utterance's final recognition
    # what a recogniser that can score given phrases on the same audio keeps for it (see Recognizer.closest)
    scoring: object | None = field(default=None, repr=False, compare=False)


class Recognizer(Protocol):
    name: str

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None, quick: bool = False) -> Transcript:
        """`expected`: the phrases that make sense now (the current state's commands), as a hint. `quick`: a
        guess, which may leave what its fast path cannot decide undecided (the utterance may still go on)."""

    def closest(self, heard: Transcript, phrases: list[str]) -> list[float] | None:
        """How likely the recogniser finds the audio of `heard` to say each of `phrases`: each one's log
        probability minus that of what it transcribed (nats; 0: as likely); None when it cannot score phrases."""


@dataclass(frozen=True)
class _Scoring:
    encoding: np.ndarray  # the utterance's encoder output, (1, frames, width), what follows it cut off
    ids: list[int]  # the tokens of its transcript


def command_prompt(phrases: list[str], heading: str) -> str:
    return f"{heading}: " + ", ".join(phrases) + "."


def all_phrases(vocabulary: Vocabulary) -> list[str]:
    return [entry.phrases[0] for entry in vocabulary.commands.values()] + vocabulary.prompt_examples


class WhisperEngine:
    """faster-whisper's model and tokenizer. With `window: spliced` an utterance is decoded as faster-whisper
    decodes a window (greedy or beam, no timestamps, the prompt as previous text), on a window spliced from
    the utterance's own encoding and silence's: the encoder's cost grows with what it reads, and a window cut
    short instead makes Whisper repeat the command until its token limit."""

    name = "whisper"
    FRAMES_PER_S = 100  # mel frames; the encoder halves them
    WINDOW_FRAMES = 3000
    MIN_SCORED_FRAMES = 200  # encoder frames (4 s) a phrase is scored on at least
    LOOP_TOKENS, LOOP_TOKENS_PER_S = 12, 8  # what an utterance's transcript can hold: tokens, and more per second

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
        self._silence = None
        if cfg.window is EncoderWindow.spliced or (cfg.window is EncoderWindow.auto and cfg.model_path is None and
                                                   resolved(cfg.model, self.language) is WhisperModelName.tiny_en):
            from faster_whisper.tokenizer import Tokenizer
            from faster_whisper.transcribe import get_suppressed_tokens

            self._silence = np.array(self.model.encode(np.zeros((self.model.model.n_mels, self.WINDOW_FRAMES),
                                                                np.float32)))
            self._tokenizer = Tokenizer(self.model.hf_tokenizer, self.model.model.is_multilingual,
                                        task="transcribe", language=self.language)
            self._suppressed = list(get_suppressed_tokens(self._tokenizer, [-1]))  # faster-whisper's default

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None, quick: bool = False) -> Transcript:
        # measured: prompting with only the phrases valid now lifts accuracy (clean 83 → 90 %, 10 dB 69 → 76 %)
        prompt = command_prompt(expected, self.heading) if expected else self.default_prompt
        samples = audio.astype(np.float32) / 32768.0
        if self._silence is None:
            return self._transcribe_window(samples, prompt)
        return self._transcribe_spliced(samples, prompt, quick)

    def _transcribe_window(self, samples: np.ndarray, prompt: str) -> Transcript:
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

    def _transcribe_spliced(self, samples: np.ndarray, prompt: str, quick: bool) -> Transcript:
        from faster_whisper.audio import pad_or_trim
        from faster_whisper.transcribe import get_ctranslate2_storage

        features = self.model.feature_extractor(samples)
        speech = min(features.shape[-1] - 1, self.WINDOW_FRAMES)  # its last frame is the extractor's padding
        silence = int(self.cfg.encoder_silence_s * self.FRAMES_PER_S)
        encoded = np.array(self.model.encode(pad_or_trim(features[:, :speech],
                                                         min(speech + silence, self.WINDOW_FRAMES))))
        # the encoding of the utterance and the first half of the silence after it (they saw each other, as in
        # a whole window); the rest is silence's
        kept = min((speech + silence // 2) // 2, encoded.shape[1])
        window = self._silence.copy()
        window[:, :kept] = encoded[:, :kept]
        tokenizer = self._tokenizer
        previous = tokenizer.encode(" " + prompt.strip())
        tokens = self.model.get_prompt(tokenizer, previous, without_timestamps=True)
        seconds = len(samples) / self.model.feature_extractor.sampling_rate
        most = self.LOOP_TOKENS + int(self.LOOP_TOKENS_PER_S * seconds)
        result = self.model.model.generate(
            get_ctranslate2_storage(window), [tokens], beam_size=self.cfg.beam_size,
            max_length=min(len(tokens) + most, self.model.max_length), return_scores=True,
            return_no_speech_prob=True, suppress_blank=True, suppress_tokens=self._suppressed)[0]
        ids = result.sequences_ids[0]
        text = tokenizer.decode(ids).strip()
        if len(ids) >= most or not text or result.no_speech_prob > self.cfg.spliced_no_speech_max:
            # the spliced window is the fast path for speech; what it would not take is decided on the whole
            # window: a loop, more than the audio can hold ("get, get, get, ...", made of a short word now and
            # then: 2 of 240 tuning clips), or no speech heard. Not for a guess: the recogniser cannot be
            # stopped, and speech going on would find it busy for 600 ms
            if quick:
                return Transcript(text, 0.0, decided=False)
            return self._transcribe_window(samples, prompt)
        logprob = result.scores[0] * len(ids) / (len(ids) + 1)  # faster-whisper's average log probability
        # phrases are scored on the utterance and 1 s after it: on the whole window the decoder costs 4-5 times
        # as much (measured on tuning clips)
        scored = min(window.shape[1], max(self.MIN_SCORED_FRAMES, (speech + self.FRAMES_PER_S) // 2))
        return Transcript(text, math.exp(logprob), scoring=_Scoring(window[:, :scored], list(ids)))

    def closest(self, heard: Transcript, phrases: list[str]) -> list[float] | None:
        """Every phrase is scored by the decoder on the utterance's encoding, as Whisper writes it (" Take
        point."): the sum of its tokens' log probabilities, against the same for the transcript."""
        scoring = heard.scoring
        if not phrases or not isinstance(scoring, _Scoring):
            return None
        scores = self.phrase_scores(scoring, phrases)
        return [s - scores[-1] for s in scores[:-1]]

    def phrase_scores(self, scoring: _Scoring, phrases: list[str]) -> list[float]:
        """The phrases' log probabilities on the encoding, and last the transcript's, in one batch."""
        from faster_whisper.transcribe import get_ctranslate2_storage

        tokenizer = self._tokenizer
        # no end of text token: align() gives it probability 0 after any text (log 1e-30 for every sequence,
        # measured), so it only added the same constant to every score
        sequences = [tokenizer.encode(" " + p[:1].upper() + p[1:] + ".") for p in phrases]
        sequences.append(list(scoring.ids))
        batch = np.ascontiguousarray(np.repeat(scoring.encoding, len(sequences), axis=0))
        results = self.model.model.align(get_ctranslate2_storage(batch),
                                         list(tokenizer.sot_sequence) + [tokenizer.no_timestamps], sequences,
                                         2 * scoring.encoding.shape[1])
        return [float(np.sum(np.log(np.maximum(r.text_token_probs, 1e-30)))) for r in results]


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

    def transcribe(self, audio: np.ndarray, expected: list[str] | None = None, quick: bool = False) -> Transcript:
        commanded = self._decode("commands", audio)
        if not commanded:
            return Transcript("", 0.0, no_speech=True)
        free = set(re.findall(r"[a-z']+", self._decode("free", audio)))
        words = commanded.split()
        agreement = sum(w in free for w in words) / len(words)
        # measured: accepting partial agreement let 50 of 126 chatter and noise clips through; a command
        # counts only when the free decoding heard every one of its words
        return Transcript(commanded, agreement, no_speech=agreement < 1.0)

    def closest(self, heard: Transcript, phrases: list[str]) -> list[float] | None:
        return None  # the grammar search already chose among the phrases


def make_recognizer(cfg: EngineConfig, vocabulary: Vocabulary) -> Recognizer:
    if cfg.kind is EngineKind.whisper:
        return WhisperEngine(cfg, vocabulary)
    return PocketsphinxEngine(cfg, vocabulary)
