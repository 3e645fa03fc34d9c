"""From a transcript to an intent: normalise, match the commands of the current FSM state, fill slots,
ask yes/no before destructive commands. Anything unclear is rejected (the user is asked to repeat),
never guessed."""

from __future__ import annotations

import difflib
import time
from dataclasses import dataclass, field
from enum import StrEnum

from shared.commands import Command
from shared.vocabulary import ParseError, Vocabulary, normalise, parse_phrase

FUZZY_MIN = 0.85  # how alike a misheard phrase must be to count (difflib ratio), among every command
FUZZY_MIN_IN_STATE = 0.75  # among the few commands the current state allows, a looser match is safe


class Outcome(StrEnum):
    intent = "intent"
    rejected = "rejected"
    confirm = "confirm"  # a destructive command waits for yes/no
    cancelled = "cancelled"


@dataclass
class Understanding:
    outcome: Outcome
    command: Command | None = None
    slots: dict = field(default_factory=dict)
    confidence: float = 0.0
    reason: str = ""
    normalised: str = ""


def words_to_numbers(words: list[str], numbers: dict[str, int]) -> list[str]:
    """'twenty five' → '25', 'two hundred' → '200', 'one hundred and five' → '105'."""
    out: list[str] = []
    value: int | None = None
    for w in words + [""]:
        n = numbers.get(w)
        if n is not None:
            if n == 100:
                value = (value or 1) * 100
            else:
                value = (value or 0) + n
            continue
        if w == "and" and value is not None:
            continue
        if value is not None:
            out.append(str(value))
            value = None
        if w:
            out.append(w)
    return out


class Understander:
    def __init__(self, vocabulary: Vocabulary, min_confidence: float, confirm_timeout_s: float = 6.0):
        self.vocab = vocabulary
        self.min_confidence = min_confidence
        self.confirm_timeout_s = confirm_timeout_s
        self.pending: tuple[Understanding, float] | None = None
        self._units = {alias: unit for unit, aliases in vocabulary.units.items() for alias in aliases}
        self._phrases = sorted(((p, c) for c, e in vocabulary.commands.items() for p in e.phrases),
                               key=lambda pc: -len(pc[0]))

    def expected_phrases(self, allowed: set[Command] | None) -> list[str] | None:
        """What makes sense to hear now: the allowed commands' phrases, or yes/no while a question is open."""
        if self.pending is not None:
            return self.vocab.confirm.yes + self.vocab.confirm.no
        if allowed is None:
            return None
        phrases = []
        for command, entry in self.vocab.commands.items():
            if command in allowed:
                phrases += [entry.phrases[0] + (f" 50 {entry.slot.unit}" if entry.slot else "")] + entry.phrases[1:]
        return phrases

    def normalise(self, text: str) -> str:
        text = text.lower().replace("%", " percent ")
        for alias in sorted(self._units, key=len, reverse=True):
            if " " in alias:
                text = text.replace(alias, self._units[alias])
        words = [w.strip(".-") for w in normalise(text).split()]
        words = [self._units.get(w, w) for w in words if w and w not in self.vocab.fillers]
        # Whisper sometimes repeats a short command ("begin, begin."): one is meant
        words = [w for i, w in enumerate(words) if i == 0 or w != words[i - 1]]
        return " ".join(words_to_numbers(words, self.vocab.numbers))

    def understand(self, text: str, engine_confidence: float, allowed: set[Command] | None) -> Understanding:
        said = self.normalise(text)
        if not said:
            return Understanding(Outcome.rejected, reason="nothing understood: please repeat", normalised=said)
        if self.pending is not None:
            answer = self._answer(said, engine_confidence)
            if answer is not None:
                return answer
        return self._command(said, engine_confidence, allowed)

    def _answer(self, said: str, confidence: float) -> Understanding | None:
        pending, asked_at = self.pending
        if time.monotonic() - asked_at > self.confirm_timeout_s:
            self.pending = None
            return None
        if said in self.vocab.confirm.yes:
            self.pending = None
            return Understanding(Outcome.intent, pending.command, pending.slots, confidence, normalised=said)
        if said in self.vocab.confirm.no:
            self.pending = None
            return Understanding(Outcome.cancelled, pending.command, reason=f"{pending.command.value} cancelled",
                                 normalised=said)
        return None  # something else: taken as a new command

    def _match(self, said: str, allowed: set[Command] | None) -> tuple[Command, dict, float]:
        try:
            command, slots = parse_phrase(said, self.vocab)
            return command, slots, 1.0
        except ParseError as exc:
            if "is not a command" not in str(exc):
                raise
        # misheard: the closest phrase, if it is close enough (slots need an exact phrase)
        best, score = None, 0.0
        for phrase, command in self._phrases:
            if self.vocab.commands[command].slot is not None or (allowed is not None and command not in allowed):
                continue
            ratio = difflib.SequenceMatcher(None, said, phrase).ratio()
            if ratio > score:
                best, score = command, ratio
        if best is None or score < (FUZZY_MIN if allowed is None else FUZZY_MIN_IN_STATE):
            raise ParseError(f"'{said}' is not a command: please repeat")
        return best, {}, score

    def _command(self, said: str, confidence: float, allowed: set[Command] | None) -> Understanding:
        try:
            command, slots, score = self._match(said, allowed)
        except ParseError as exc:
            return Understanding(Outcome.rejected, reason=str(exc), normalised=said)
        # the phrase match carries most of the evidence (a short exact command scores low in the recogniser's
        # own terms); the recogniser's confidence decides between a fair and a poor fuzzy match
        confidence = score * (0.5 + 0.5 * confidence)
        if allowed is not None and command not in allowed:
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 f"'{command.value}' is not available now", said)
        if confidence < self.min_confidence:
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 f"not sure I heard '{command.value}' (confidence {confidence:.2f}): please repeat",
                                 said)
        result = Understanding(Outcome.intent, command, slots, confidence, normalised=said)
        if command in self.vocab.destructive:
            self.pending = (result, time.monotonic())
            return Understanding(Outcome.confirm, command, slots, confidence,
                                 f"say 'yes' to {command.value}, 'no' to keep it", said)
        return result
