"""From a transcript to an intent: normalise, match the commands of the current FSM state, fill slots,
ask yes/no before destructive commands. Anything unclear is rejected (the user is asked to repeat),
never guessed: a command covers the whole utterance (other words make it chatter; "stop" apart, obeyed as
the first clause, since a wrong stop only stops the robot), a misheard phrase must have the phrase's words,
a program name must be one that is saved (no name: asked back), and a command that moves the robot or
changes the mode is obeyed only as an exact phrase (nearly heard, it is asked back). What is no command at
all may be asked back as the allowed phrase the recogniser scores close to it on the audio."""

from __future__ import annotations

import difflib
import itertools
import math
import re
import time
from dataclasses import dataclass, field
from enum import StrEnum

from shared.commands import Command
from shared.vocabulary import ParseError, Vocabulary, normalise, parse_phrase

FUZZY_MIN = 0.85  # how alike a misheard phrase must be to count (difflib ratio), among every command
FUZZY_MIN_IN_STATE = 0.75  # among the few commands the current state allows, a looser match is safe
WORD_MIN = 0.6  # each word of a misheard phrase this alike to the phrase's word in its place
JOINED_MIN = 0.9  # words run together or split ("takepoint"): the letters this alike
CLOSEST_SCORE = 0.9  # the match score of a phrase the recogniser scored close to what it heard (a misheard one)
# The recogniser's best phrase on the audio (log probabilities, nats) counts if it has as many words as what
# was heard (one more or fewer), is ahead of every other command's phrases by CLOSEST_AHEAD, at most
# CLOSEST_BELOW under the transcript, and looks like it (NEAR_LETTERS_MIN alike in letters); or, looking like
# it or not, if it is CLOSEST_AHEAD_CLEAR ahead and at most CLOSEST_BELOW_CLEAR under. Chosen on the tuning
# clips, against the look-alike rule without a lead: clean 0.954 → 0.962, 10 dB 0.896 → 0.912, 5 dB 0.792 →
# 0.815, 1 → 0 wrong, no chatter taken
NEAR_LETTERS_MIN = 0.5
CLOSEST_BELOW, CLOSEST_AHEAD = 5.0, 1.0
CLOSEST_BELOW_CLEAR, CLOSEST_AHEAD_CLEAR = 8.0, 4.0
CLAUSE_END = re.compile(r"[,.;:!?]")  # the decoder's punctuation between clauses
MAX_REPEATS = 3  # a phrase heard more often than this in one utterance is a decoding loop, not a command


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
        self.programs: list[str] | None = None  # the saved programs (from the playback service), when known
        self._units = {unit: unit for unit in vocabulary.units} | {
            alias: unit for unit, aliases in vocabulary.units.items() for alias in aliases}
        self._phrases = sorted(((p, c) for c, e in vocabulary.commands.items() for p in e.phrases),
                               key=lambda pc: -len(pc[0]))
        self._command_of = dict(self._phrases)

    def expected_phrases(self, allowed: set[Command] | None) -> list[str] | None:
        """What makes sense to hear now: the allowed commands' phrases, or yes/no while a question is open."""
        if self.pending is not None:
            return self.vocab.confirm.yes + self.vocab.confirm.no
        if allowed is None:
            return None
        phrases = []
        for command, entry in self.vocab.commands.items():
            if command in allowed:
                unit = self._unit_word(entry.slot.unit) if entry.slot else ""
                phrases += [entry.phrases[0] + unit] + entry.phrases[1:]
        return phrases

    def _unit_word(self, unit: str) -> str:
        """The unit after a slot command's phrase ("set speed" + " percent"), never a value: a number in the
        prompt is what Whisper then hears (measured on the tuning voices: with "set speed 50 percent", 12 of
        384 slot commands were taken as 50, "thirty" among them; with the unit alone 2 wrong and 3 % fewer
        right). '' for a unit without words (joint)."""
        words = self.vocab.units.get(unit)
        return f" {words[0]}" if words else ""

    def normalise(self, text: str) -> str:
        text = text.lower().replace("%", " percent ")
        for alias in sorted(self._units, key=len, reverse=True):
            if " " in alias:
                text = text.replace(alias, self._units[alias])
        words = [w.strip(".-") for w in normalise(text).split()]
        words = [self._units.get(w, w) for w in words if w and w not in self.vocab.fillers]
        # Whisper sometimes repeats a short command ("begin, begin.", "release hand, release hand"): one is
        # meant. Said more than MAX_REPEATS times it is a decoding loop ("play, play, ..." for "play the
        # radio a bit louder"), and stays as heard: no command
        return " ".join(words_to_numbers(_once(words), self.vocab.numbers))

    def whole_command(self, text: str, allowed: set[Command] | None) -> bool:
        """Whether `text` is a whole command as it stands: a yes/no while a question is open, or an allowed
        command's phrase said exactly, its number and unit said, that no other allowed command's longer phrase
        begins with, so nothing the user may still add would change it ('only x' is not: 'only x and y' may
        follow; nor is a program's name; 'stop' is, 'stop robot' being the same command)."""
        said = self.normalise(text)
        if not said:
            return False
        if self.pending is not None:
            return said in self.vocab.confirm.yes or said in self.vocab.confirm.no
        return self._more_may_follow(said, allowed) is False

    def may_go_on(self, text: str, allowed: set[Command] | None) -> bool:
        """Whether `text` is an allowed command that the user may still be saying: another allowed command's
        phrase goes on from it ('only x': 'only x and z'), a program's name or a unit may follow."""
        said = self.normalise(text)
        return bool(said) and self.pending is None and self._more_may_follow(said, allowed) is True

    def _more_may_follow(self, said: str, allowed: set[Command] | None) -> bool | None:
        """None: `said` is no allowed command with every word it needs; else whether more may follow."""
        try:
            command, _slots = parse_phrase(said, self.vocab, names=False)
        except ParseError:
            return None
        if allowed is None or command not in allowed:
            return None
        entry = self.vocab.commands[command]
        if entry.takes_name:
            return True  # a program's name may have more words to come
        if entry.slot is not None and entry.slot.unit in self.vocab.units and not said.endswith(" " + entry.slot.unit):
            return True  # "set speed 50": its unit may follow
        longer = (p for c, e in self.vocab.commands.items() if c in allowed and c is not command for p in e.phrases)
        return any(p.startswith(said + " ") for p in longer)

    def understand(self, text: str, engine_confidence: float, allowed: set[Command] | None,
                   refuse=None, closest=None) -> Understanding:
        """refuse(command) → why the command is not available now (None: it is), in the user's words.
        closest(phrases) → each phrase's log probability on the same audio minus the transcript's (nats), or
        None (the recogniser cannot score phrases): asked when what was heard is no command, with the allowed
        phrases that need no number or name (never while a yes/no question is open: an answer is heard as
        said)."""
        said = self.normalise(text)
        if not said:
            return Understanding(Outcome.rejected, reason="nothing understood: please repeat", normalised=said)
        asked = self.pending is not None
        if asked:
            answer = self._answer(said, engine_confidence)
            if answer is not None:
                return answer
        understood = self._command(said, engine_confidence, allowed, refuse)
        if understood.command is None:
            stop = self._leading_stop(text, allowed)
            if stop is not None:
                return self._command(stop, engine_confidence, allowed, refuse)
        if understood.command is None and closest is not None and not asked:
            candidates = self.closest_candidates(allowed)
            phrase = self._closest_phrase(said, candidates, closest(candidates)) if candidates else None
            if phrase is not None:
                # its evidence is the recogniser's score, not the transcript's confidence
                return self._command(phrase, 1.0, allowed, refuse, heard=said)
        return understood

    def understand_held(self, text: str, engine_confidence: float, allowed: set[Command] | None,
                        refuse=None) -> Understanding:
        """An utterance held open in babble for a longer command (Endpointer.hold): what came after the user's
        words may be the babble's, which the decoder writes as clauses after them ('only x, only x, ...',
        'only x and y, z'). The most of its first clauses that is a command's phrase said exactly is taken
        ('only x, and z' → 'only x and z'; 'only x, y and z, only x,' → 'only x'), never a phrase like one
        (that took 'only x, y and z' for 'only x and z'); without one it is refused."""
        if self.pending is not None:
            return self.understand(text, engine_confidence, allowed, refuse)
        clauses = [c for c in CLAUSE_END.split(text) if self.normalise(c)]
        for k in range(len(clauses), 0, -1):
            said = self.normalise(" ".join(clauses[:k]))
            try:
                parse_phrase(said, self.vocab, names=False)
            except ParseError:
                continue
            return self.understand(said, engine_confidence, allowed, refuse)
        said = self.normalise(text)
        return Understanding(Outcome.rejected, reason=f"'{said}' is no command said clearly over the talk around "
                             "you: please say it again", normalised=said)

    def _leading_stop(self, text: str, allowed: set[Command] | None) -> str | None:
        """A stop phrase that is the transcript's first clause, words after it or not: in noise the decoder
        writes a clear "stop" and then words it made of the noise ("stop, or not.", "stop robot, save the
        robot.": 5 of the 38 stops lost at 10 dB on the tuning voices). Only stop is taken from part of an
        utterance: obeyed by mistake it stops the robot, the safe side; every other command must be the whole
        of it."""
        if allowed is not None and Command.stop not in allowed:
            return None
        clauses = (self.normalise(c) for c in CLAUSE_END.split(text))
        first = next((c for c in clauses if c), "")  # a filler clause first ("okay, stop") says nothing
        return first if first in {self.normalise(p) for p in self.vocab.commands[Command.stop].phrases} else None

    def _closest_phrase(self, said: str, phrases: list[str], scores: list[float] | None) -> str | None:
        """The recogniser's best phrase if it is clearly the one of its command (see CLOSEST_AHEAD), else None."""
        if not scores:
            return None
        first = max(range(len(phrases)), key=lambda i: scores[i])
        best, command = phrases[first], self._command_of[phrases[first]]
        others = [s for p, s in zip(phrases, scores) if self._command_of[p] is not command]
        ahead, below = scores[first] - max(others, default=-math.inf), -scores[first]
        if ahead >= CLOSEST_AHEAD_CLEAR and below <= CLOSEST_BELOW_CLEAR and _as_long(said, best):
            return best
        return best if ahead >= CLOSEST_AHEAD and below <= CLOSEST_BELOW and _near(said, best) else None

    def closest_candidates(self, allowed: set[Command] | None) -> list[str]:
        """The allowed commands' phrases that need no number or name (those need their words heard)."""
        return [p for c, e in self.vocab.commands.items()
                if (allowed is None or c in allowed) and e.slot is None and not e.takes_name for p in e.phrases]

    def forget_question(self) -> None:
        """The mode changed (or the question timed out): an open yes/no no longer applies."""
        self.pending = None

    def _answer(self, said: str, confidence: float) -> Understanding | None:
        pending, asked_at = self.pending
        self.pending = None  # answered, timed out, or replaced by another command: the question is over
        if time.monotonic() - asked_at > self.confirm_timeout_s:
            return None
        if said in self.vocab.confirm.yes:
            return Understanding(Outcome.intent, pending.command, pending.slots, pending.confidence, normalised=said)
        if said in self.vocab.confirm.no:
            return Understanding(Outcome.cancelled, pending.command,
                                 reason=f"'{self.vocab.spoken(pending.command)}' cancelled", normalised=said)
        return None  # something else: taken as a new command

    def _match(self, said: str, allowed: set[Command] | None) -> tuple[Command, dict, float]:
        try:
            command, slots = parse_phrase(said, self.vocab, names=False)
            return command, slots, 1.0
        except ParseError as exc:
            if "is not a command" not in str(exc):
                raise
        # misheard: the closest phrase with the utterance's words, if close enough (slots and names need an
        # exact phrase); among the state's commands first, then any, so that a command of another state is
        # refused by its name with the way to it ("and spline" in idle), not as no command at all
        if allowed is not None:
            best, score = self._closest(said, allowed)
            if best is not None and score >= FUZZY_MIN_IN_STATE:
                return best, {}, score
        best, score = self._closest(said, None)
        if best is None or score < FUZZY_MIN:
            raise ParseError(f"'{said}' is not a command: please repeat")
        return best, {}, score

    def _closest(self, said: str, among: set[Command] | None) -> tuple[Command | None, float]:
        best, score = None, 0.0
        for phrase, command in self._phrases:
            entry = self.vocab.commands[command]
            if entry.slot is not None or entry.takes_name or (among is not None and command not in among):
                continue
            ratio = _alike(said, phrase)
            if ratio > score:
                best, score = command, ratio
        return best, score

    def _command(self, said: str, confidence: float, allowed: set[Command] | None, refuse=None,
                 heard: str | None = None) -> Understanding:
        """heard: what was heard, when `said` is the phrase the recogniser scored close to it (asked back)."""
        try:
            command, slots, score = self._match(said, allowed)
        except ParseError as exc:
            return Understanding(Outcome.rejected, reason=str(exc), normalised=said)
        if heard is not None:
            score, said = min(score, CLOSEST_SCORE), heard
        spoken = self.vocab.spoken(command)
        # the phrase match carries most of the evidence (a short exact command scores low in the recogniser's
        # own terms); the recogniser's confidence decides between a fair and a poor fuzzy match
        confidence = score * (0.5 + 0.5 * confidence)
        if allowed is not None and command not in allowed:
            why = refuse(command) if refuse is not None else None
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 why or f"'{spoken}' is not available now: say 'help' to hear what is", said)
        if confidence < self.min_confidence:
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 f"not sure I heard '{spoken}': please repeat", said)
        name = slots.get("name")
        if isinstance(name, str) and self.programs is not None and name not in self.programs:
            saved = ", ".join(f"'{p}'" for p in self.programs) or "none yet"
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 f"no program called '{name}' (saved: {saved})", said)
        if isinstance(name, str) and self.programs is None:
            return Understanding(Outcome.rejected, command, slots, confidence,
                                 "the saved programs are not known yet (is the playback service running?)", said)
        result = Understanding(Outcome.intent, command, slots, confidence, normalised=said)
        if self.vocab.commands[command].takes_name and not name:
            # no name: the newest program replaces the one loaded and the settings said for it; and a short
            # word is easily misheard (a dialog session heard "play" as "load")
            self.pending = (result, time.monotonic())
            return Understanding(Outcome.confirm, command, slots, confidence,
                                 f"'{spoken}' without a name loads the newest program: say 'yes' to load it, "
                                 "'no' to keep what is loaded", said)
        if command in self.vocab.destructive:
            self.pending = (result, time.monotonic())
            return Understanding(Outcome.confirm, command, slots, confidence,
                                 f"say 'yes' to {spoken}, 'no' to keep it", said)
        # nearly heard, a command that would move the robot or change the mode is asked back; a phrase the
        # recogniser found close to what it heard is asked back whatever it does, "stop" apart
        # (on the evaluation voices 41 such were right and 6 wrong, "x axis" for "z axis" among them)
        closest_pick = heard is not None and command is not Command.stop
        if (score < 1.0 and command in self.vocab.exact_only) or closest_pick:
            self.pending = (result, time.monotonic())
            return Understanding(Outcome.confirm, command, slots, confidence,
                                 f"did you mean '{spoken}'? say 'yes' or 'no'", said)
        return result


def _once(words: list[str]) -> list[str]:
    """A word said up to MAX_REPEATS times in a row once, and the words once when they are one phrase said
    up to MAX_REPEATS times, the last time perhaps cut short ("set blend 5 mm, set blend": Whisper's loop
    stopped by the end of the audio); else as they are."""
    runs = [list(run) for _, run in itertools.groupby(words)]
    words = [w for run in runs for w in (run[:1] if len(run) <= MAX_REPEATS else run)]
    for n in range(1, len(words)):  # the shortest phrase first
        copies, cut = divmod(len(words), n)
        if words == (words[:n] * (copies + 1))[:len(words)]:
            return words[:n] if copies + (cut > 0) <= MAX_REPEATS else words
    return words


def _as_long(said: str, phrase: str) -> bool:
    """As many words, one more or fewer: a phrase that would leave words of the utterance unexplained is not
    what it said (the decoder scores "Switch." high on "switch the light off when you leave": a phrase's log
    probability is not lowered by the audio it leaves out)."""
    return abs(len(said.split()) - len(phrase.split())) <= 1


def _near(said: str, phrase: str) -> bool:
    """Whether a phrase the recogniser scored close to the audio could be what it transcribed (see
    NEAR_LETTERS_MIN): "phone" → "home", not "set blend i made the digger" → "help" nor "why i did that" →
    "stop"."""
    return _as_long(said, phrase) and difflib.SequenceMatcher(None, said, phrase).ratio() >= NEAR_LETTERS_MIN


def _alike(said: str, phrase: str) -> float:
    """How alike an utterance is to a phrase (difflib ratio, 0-1), 0 unless it has the phrase's words: as many,
    each like the phrase's word in its place, or the same letters with the words run together or split."""
    words, wanted = said.split(), phrase.split()
    if len(words) != len(wanted):
        # run together or split, the letters stay (one misheard at most): "take point on" is not "take point"
        letters, wanted_letters = said.replace(" ", ""), phrase.replace(" ", "")
        if abs(len(letters) - len(wanted_letters)) > 1:
            return 0.0
        joined = difflib.SequenceMatcher(None, letters, wanted_letters).ratio()
        return joined if joined >= JOINED_MIN else 0.0
    if any(difflib.SequenceMatcher(None, a, b).ratio() < WORD_MIN for a, b in zip(words, wanted)):
        return 0.0
    return difflib.SequenceMatcher(None, said, phrase).ratio()
