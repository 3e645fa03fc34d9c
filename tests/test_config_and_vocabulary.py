"""Configuration files with environment overrides, and the vocabulary the keyboard parses."""

import pytest

from services.fsm.config import FsmSettings
from shared.commands import Command
from shared.config import ConfigError, load_settings
from shared.vocabulary import ParseError, load_vocabulary, parse_phrase


def test_files_then_environment(tmp_path, monkeypatch):
    (tmp_path / "common.yaml").write_text("cell: hall3\nbus: {port: 1999, host: broker.local}\n")
    (tmp_path / "fsm.yaml").write_text("min_confidence: 0.7\nbus: {port: 2001}\n")
    monkeypatch.setenv("NOCODE_CONFIG_DIR", str(tmp_path))
    settings = load_settings(FsmSettings)
    assert (settings.cell, settings.bus.host, settings.bus.port, settings.min_confidence) == \
        ("hall3", "broker.local", 2001, 0.7)
    monkeypatch.setenv("NOCODE_BUS__PORT", "2002")
    monkeypatch.setenv("NOCODE_MIN_CONFIDENCE", "0.9")
    settings = load_settings(FsmSettings)
    assert (settings.bus.port, settings.bus.host, settings.min_confidence) == (2002, "broker.local", 0.9)


def test_project_config_loads():
    settings = load_settings(FsmSettings)
    assert settings.bus.port == 18830 and settings.cell == "cell1"


@pytest.mark.parametrize("content,message", [
    ("min_confidence: 2\n", "min_confidence: Input should be less than or equal to 1"),
    ("min_confidenc: 0.5\n", "min_confidenc: Extra inputs are not permitted"),
    ("cell: 'a/b'\n", "not a valid topic segment"),
    ("bus: [1, 2\n", "unreadable YAML"),
])
def test_bad_config_is_one_clear_error(tmp_path, monkeypatch, content, message):
    (tmp_path / "fsm.yaml").write_text(content)
    monkeypatch.setenv("NOCODE_CONFIG_DIR", str(tmp_path))
    with pytest.raises(ConfigError, match=message):
        load_settings(FsmSettings)


def test_missing_config_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("NOCODE_CONFIG_DIR", str(tmp_path / "nowhere"))
    with pytest.raises(ConfigError, match="does not exist"):
        load_settings(FsmSettings)


def test_missing_password_file_says_how_to_fix(tmp_path):
    settings = FsmSettings(bus={"secrets_dir": tmp_path})
    with pytest.raises(ConfigError, match="make broker-setup"):
        settings.bus.password_for("fsm")


@pytest.mark.parametrize("text,command,slots", [
    ("take point", Command.take_point, {}),
    ("Get point!", Command.take_point, {}),
    ("take_point", Command.take_point, {}),
    ("teaching mode", Command.teaching_mode, {}),
    ("set speed 50", Command.set_speed, {"value": 50.0, "unit": "percent"}),
    ("speed 25 %", Command.set_speed, {"value": 25.0, "unit": "percent"}),
    ("blend radius 5 mm", Command.set_blend, {"value": 5.0, "unit": "mm"}),
    ("load program bracket weld", Command.load, {"name": "bracket weld"}),
])
def test_phrases(text, command, slots):
    assert parse_phrase(text) == (command, slots)


@pytest.mark.parametrize("text,message", [
    ("set speed 200", "out of range: allowed 1-100 percent"),
    ("set speed fast", "needs a number"),
    ("make coffee", "is not a command"),
    ("take point now", "is not a command"),
])
def test_unusable_phrases_are_refused(text, message):
    with pytest.raises(ParseError, match=message):
        parse_phrase(text)


def test_vocabulary_has_every_command_and_no_phrase_twice():
    vocab = load_vocabulary()
    assert set(vocab.commands) == set(Command)
    phrases = [p for entry in vocab.commands.values() for p in entry.phrases]
    assert len(phrases) == len(set(phrases))


@pytest.mark.parametrize("vad", [{"early_end_ms": 400}, {"early_end_ms": 60}, {"speculate_ms": 0}])
def test_an_early_end_outside_the_pause_and_the_hangover_is_refused(vad):
    from services.voice.config import VadConfig

    with pytest.raises(ValueError, match="early_end_ms"):
        VadConfig(**vad)
    assert VadConfig(**{**vad, "early_end_ms": 0}).early_end_ms == 0  # off: nothing to check
