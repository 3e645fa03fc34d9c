"""The command vocabulary (config/vocabulary.yaml) and the exact-phrase parser the keyboard input uses.

The voice service builds its fuller language understanding on the same vocabulary.
"""

from __future__ import annotations

import os
import re
from functools import lru_cache
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from shared.commands import Command
from shared.config import ConfigError, config_dir


class Slot(BaseModel):
    model_config = ConfigDict(extra="forbid")
    unit: str
    min: float
    max: float


class Entry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    phrases: list[str] = Field(min_length=1)
    description: str
    slot: Slot | None = None
    takes_name: bool = Field(False, description="A free name may follow the phrase (e.g. a program name).")


class Confirm(BaseModel):
    model_config = ConfigDict(extra="forbid")
    yes: list[str]
    no: list[str]


class Vocabulary(BaseModel):
    model_config = ConfigDict(extra="forbid")
    language: str = Field(description="ISO 639-1 code of the language spoken, e.g. en, de.")
    commands: dict[Command, Entry]
    confirm: Confirm = Confirm(yes=["yes"], no=["no"])
    destructive: list[Command] = Field(default_factory=list)
    exact_only: list[Command] = Field(default_factory=list, description=(
        "Commands that move the robot or change the mode: a phrase heard only nearly is asked back "
        "(yes / no), never obeyed as heard."))
    numbers: dict[str, int] = Field(default_factory=dict)
    units: dict[str, list[str]] = Field(default_factory=dict)
    fillers: list[str] = Field(default_factory=list)
    prompt_heading: str = Field("Robot commands", description="The recogniser's prompt: this, then the phrases.")
    prompt_examples: list[str] = Field(default_factory=list, description=(
        "Phrases with values and answers added to the recogniser's prompt, e.g. 'set speed 50 percent'."))

    @model_validator(mode="after")
    def _every_command_has_words(self):
        missing = set(Command) - set(self.commands)
        if missing:
            raise ValueError(f"no phrases for: {', '.join(sorted(missing))}")
        owners: dict[str, Command] = {}
        for command, entry in self.commands.items():
            for phrase in entry.phrases:
                if owners.setdefault(normalise(phrase), command) is not command:
                    raise ValueError(f"'{phrase}' is a phrase of both {owners[normalise(phrase)].value} and "
                                     f"{command.value}")
        return self

    def spoken(self, command: Command) -> str:
        """What a user says for the command (its primary phrase), for answers and refusals."""
        return self.commands[command].phrases[0]


def vocabulary_path() -> Path:
    return Path(os.environ.get("NOCODE_VOCABULARY", config_dir() / "vocabulary.yaml"))


@lru_cache(maxsize=4)
def _load(path: Path) -> Vocabulary:
    try:
        return Vocabulary.model_validate(yaml.safe_load(path.read_text()))
    except OSError as exc:
        raise ConfigError(f"cannot read the vocabulary {path}: {exc.strerror}") from None
    except (yaml.YAMLError, ValueError) as exc:
        raise ConfigError(f"invalid vocabulary {path}: {exc}") from None


def load_vocabulary(path: Path | None = None) -> Vocabulary:
    """The vocabulary in use (NOCODE_VOCABULARY, else config/vocabulary.yaml), or the one at path."""
    return _load(path or vocabulary_path())


def normalise(text: str) -> str:
    return " ".join(re.sub(r"[^\w\s.%-]", " ", text.lower()).split())


class ParseError(ValueError):
    pass


def parse_phrase(text: str, vocabulary: Vocabulary | None = None,
                 names: bool = True) -> tuple[Command, dict[str, float | str]]:
    """A typed phrase ("take point", "set speed 50", and with `names` the command's own name "take_point")
    → (command, slots)."""
    vocab = vocabulary or load_vocabulary()
    words = normalise(text)
    if names and words.replace(" ", "_") in Command.__members__:
        words = vocab.commands[Command(words.replace(" ", "_"))].phrases[0]
    # longest phrase first, so "set speed 50" is not read as "speed"
    candidates = sorted(((p, c) for c, e in vocab.commands.items() for p in e.phrases), key=lambda pc: -len(pc[0]))
    for phrase, command in candidates:
        if words == phrase or words.startswith(phrase + " "):
            rest = words[len(phrase):].strip()
            entry = vocab.commands[command]
            if entry.slot is None:
                if rest and not entry.takes_name:
                    continue
                return command, ({"name": rest} if rest else {})
            return command, _number_slot(vocab.spoken(command), entry.slot, rest)
    raise ParseError(f"{text!r} is not a command; say 'help' for the list")


def _number_slot(said: str, slot: Slot, rest: str) -> dict[str, float | str]:
    """said: the command's phrase, for the refusal."""
    match = re.fullmatch(r"(-?\d+(?:\.\d+)?)\s*(%|percent|mm|millimet(?:er|re)s?)?", rest)
    if not match:
        raise ParseError(f"'{said}' needs a number ({slot.min:g}-{slot.max:g} {slot.unit})")
    value = float(match.group(1))
    if not slot.min <= value <= slot.max:
        raise ParseError(f"'{said} {value:g}' is out of range: allowed {slot.min:g}-{slot.max:g} {slot.unit}")
    return {"value": value, "unit": slot.unit}
