"""Generates the AsyncAPI 3 document of the bus from shared.topics and shared.messages.

python -m shared.asyncapi > docs/asyncapi.yaml   (make asyncapi; a test fails when the file is stale)
"""

from __future__ import annotations

import sys

import yaml
from pydantic.json_schema import models_json_schema

from shared import topics
from shared.messages import SCHEMA_VERSION


def build() -> dict:
    models = sorted({c.model for c in topics.CHANNELS}, key=lambda m: m.__name__)
    _, schema = models_json_schema([(m, "validation") for m in models],
                                   ref_template="#/components/schemas/{model}")
    channels, operations, messages = {}, {}, {}
    for ch in topics.CHANNELS:
        name = ch.model.__name__
        publishers = {"description": "Publishing service (the broker account)."}
        if ch.publishers != topics.EVERY_SERVICE:
            publishers["enum"] = list(ch.publishers)
        channels[ch.kind] = {
            "address": f"{topics.ROOT}/{{cell}}/{{service}}/{ch.kind}",
            "description": ch.description,
            "parameters": {"cell": {"description": "Work cell id."}, "service": publishers},
            "messages": {name: {"$ref": f"#/components/messages/{name}"}},
        }
        operations[f"publish_{ch.kind}"] = {
            "action": "send",
            "channel": {"$ref": f"#/channels/{ch.kind}"},
            "messages": [{"$ref": f"#/channels/{ch.kind}/messages/{name}"}],
            "bindings": {"mqtt": {"qos": ch.qos, "retain": ch.retain}},
        }
        messages[name] = {"name": name, "title": name, "contentType": "application/json",
                          "payload": {"$ref": f"#/components/schemas/{name}"}}
    return {
        "asyncapi": "3.0.0",
        "info": {
            "title": "nocode-hrc bus",
            "version": f"{SCHEMA_VERSION}.0.0",
            "description": "MQTT topics and payloads of nocode-hrc. Generated from shared/topics.py and "
                           "shared/messages.py by `python -m shared.asyncapi`; do not edit by hand.",
        },
        "defaultContentType": "application/json",
        "servers": {"local": {"host": "127.0.0.1:18830", "protocol": "mqtt", "protocolVersion": "5"}},
        "channels": channels,
        "operations": operations,
        "components": {"messages": messages, "schemas": schema["$defs"]},
    }


def render() -> str:
    return yaml.safe_dump(build(), sort_keys=False, allow_unicode=True, width=110)


if __name__ == "__main__":
    sys.stdout.write(render())
