"""German: config/vocabulary.de.yaml with Whisper base (multilingual), joined from its two pinned packages;
the voice service and the FSM as processes, driven by a German speaker."""

import hashlib

import pytest

from services.voice.config import EngineConfig, EngineKind
from services.voice.engines import EngineError, make_recognizer
from services.voice.models import BASE_SHA256, WhisperModelName, bundled_model
from shared import topics
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from shared.messages import FsmState, Intent, Utterance
from shared.vocabulary import load_vocabulary
from tests.voice_support import stream

GERMAN = REPO_ROOT / "config" / "vocabulary.de.yaml"
SPEAKER = ("espeak", "de", 150)


def test_a_german_vocabulary_gets_the_multilingual_model_and_it_is_the_pinned_one():
    german = load_vocabulary(GERMAN)
    assert german.language == "de" and set(german.commands) == set(load_vocabulary().commands)
    folder = bundled_model(WhisperModelName.auto, "de")
    assert folder != bundled_model(WhisperModelName.auto, "en")
    digest = hashlib.sha256()
    with open(folder / "model.bin", "rb") as f:
        while chunk := f.read(1 << 22):
            digest.update(chunk)
    assert digest.hexdigest() == BASE_SHA256


@pytest.mark.parametrize("cfg,message", [
    (EngineConfig(model=WhisperModelName.tiny_en),
     "knows English only, the vocabulary is 'de': set engine.model: base"),
    (EngineConfig(kind=EngineKind.pocketsphinx), "pocketsphinx has an English model only"),
])
def test_an_english_only_recogniser_refuses_a_german_vocabulary(cfg, message):
    with pytest.raises(EngineError, match=message):
        make_recognizer(cfg, load_vocabulary(GERMAN))


def test_german_commands_drive_the_fsm(start_service, client, tmp_path):
    path = stream(["lernmodus", "punkt nehmen", "geschwindigkeit fünfzig prozent", "löschen", "ja", "hauptmenü"],
                  tmp_path, tmp_path / "session" / "de.wav", gap_s=1.2, voice=SPEAKER)
    rec = client().watch(topics.FSM_STATE, "fsm").watch(topics.INTENT, "voice").watch(topics.UTTERANCE, "voice")
    rec.start()
    german = {"NOCODE_VOCABULARY": str(GERMAN)}
    start_service("fsm", env=german)
    rec.wait_for(FsmState, timeout_s=60)  # the file is read faster than spoken: the FSM listens before it starts
    start_service("voice", env={**german, "NOCODE_AUDIO__KIND": "file", "NOCODE_AUDIO__PATH": str(path.parent),
                                "NOCODE_AUDIO__REAL_TIME": "false"})
    rec.wait_for(FsmState, lambda s: s.mode is Mode.idle and s.last_command is Command.home, timeout_s=120)
    # 'geschwindigkeit' is no command in teaching mode: refused, not taken for another one
    heard = [(u.text, u.outcome.value, u.reason) for u in rec.of(Utterance)]
    assert [i.command for i in rec.of(Intent)] == [Command.teaching_mode, Command.take_point, Command.delete,
                                                   Command.home], heard
    assert (Mode.teaching, "ready") in [(s.mode, s.sub_state) for s in rec.of(FsmState)]
