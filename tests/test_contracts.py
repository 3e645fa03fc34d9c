"""The contracts: message models, topic names, and the AsyncAPI document generated from them."""

import subprocess

import pytest
import yaml
from pydantic import ValidationError

from shared import asyncapi, topics
from shared.commands import Command
from shared.config import REPO_ROOT
from shared.messages import Header, Intent, IntentSource, Message


def test_asyncapi_document_is_up_to_date():
    committed = (REPO_ROOT / "docs" / "asyncapi.yaml").read_text()
    assert committed == asyncapi.render(), "docs/asyncapi.yaml is stale: run `make asyncapi`"


def test_the_asyncapi_projects_own_parser_accepts_the_document():
    parser = REPO_ROOT / "tests" / "asyncapi"
    assert (parser / "node_modules" / "@asyncapi" / "parser").is_dir(), \
        "the AsyncAPI parser is not installed: run `make setup` (npm ci --prefix tests/asyncapi)"
    run = subprocess.run(["node", str(parser / "check.mjs"), str(REPO_ROOT / "docs" / "asyncapi.yaml")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "error" not in run.stdout.split(), run.stdout


def test_asyncapi_declares_the_brokers_accounts_on_every_server():
    doc = yaml.safe_load(asyncapi.render())
    assert doc["components"]["securitySchemes"]["accounts"]["type"] == "userPassword"
    assert all(server["security"] for server in doc["servers"].values())
    assert {s["protocol"] for s in doc["servers"].values()} == {"mqtt", "secure-mqtt", "ws"}
    expiring = {k for k, op in doc["operations"].items() if "messageExpiryInterval" in op["bindings"]["mqtt"]}
    assert expiring == {f"publish_{c.kind}" for c in topics.CHANNELS if c.momentary}
    assert "publish_intent" in expiring and "publish_estop" not in expiring


def test_asyncapi_references_resolve_and_cover_every_channel():
    doc = yaml.safe_load(asyncapi.render())

    def resolve(ref: str):
        node = doc
        for part in ref.removeprefix("#/").split("/"):
            node = node[part]
        return node

    def refs(node):
        if isinstance(node, dict):
            for k, v in node.items():
                yield from ([v] if k == "$ref" else refs(v))
        elif isinstance(node, list):
            for v in node:
                yield from refs(v)

    for ref in refs(doc):
        resolve(ref)  # KeyError if dangling
    assert set(doc["channels"]) == {c.kind for c in topics.CHANNELS}
    intent = doc["components"]["schemas"]["Intent"]
    assert intent["additionalProperties"] is False and "command" in intent["required"]
    assert doc["operations"]["publish_state"]["bindings"]["mqtt"] == {"qos": 1, "retain": True}


def test_topics_are_namespaced_by_cell_and_publisher():
    assert topics.FSM_STATE.topic("cell1", "fsm") == "nocode/v1/cell1/fsm/state"
    assert topics.INTENT.pattern("cell2") == "nocode/v1/cell2/+/intent"
    assert topics.parse("nocode/v1/cell1/voice/intent") == ("cell1", "voice", "intent")
    with pytest.raises(ValueError, match="does not publish"):
        topics.FSM_STATE.topic("cell1", "cli")
    with pytest.raises(ValueError, match="not a valid topic segment"):
        topics.topic("cell/#", "fsm", "state")
    every_publisher = {p for c in topics.CHANNELS for p in c.publishers} - {"*"}
    assert every_publisher <= set(topics.SERVICES), "every publisher needs a broker account"


def test_messages_refuse_unknown_fields_and_other_schema_versions():
    with pytest.raises(ValidationError, match="schema_version 2 is not supported"):
        Header(schema_version=2)
    with pytest.raises(ValidationError, match="Extra inputs"):
        Intent(command=Command.home, source=IntentSource.gui, urgent=True)
    with pytest.raises(ValidationError):
        Intent(command="fly", source=IntentSource.gui)
    roundtrip = Intent.model_validate_json(Intent(command=Command.set_speed, slots={"value": 50.0},
                                                  source=IntentSource.voice, confidence=0.8).model_dump_json())
    assert roundtrip.slots == {"value": 50.0} and roundtrip.header.schema_version == 1


def test_every_model_on_a_channel_is_a_headed_message():
    for channel in topics.CHANNELS:
        assert issubclass(channel.model, Message)
        assert "header" in channel.model.model_fields
